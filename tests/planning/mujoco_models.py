"""MJCF models of the planner's two robot models for MuJoCo, built from a mission's numbers.

Nothing here is shared with the planner: the geometry, masses and constraints are written out
again as MuJoCo bodies, joints and equalities, so that a test can check the planner's forces and
motion against an engine that solves them on its own.

    diff_drive_xml   a rigid differential-drive robot on a floor: chassis on a free joint, two
                     driven wheels on hinges, two frictionless casters (examples/diff-circle.yaml)
    paper_xml        the paper's two point masses as polar joint chains (hinge θ, slide r) held
                     by an equality r1 = R and a tendon equality |p2 − p1| = l (circle.yaml)
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.mission.model import Mission, Robot

TIMESTEP_S = 0.001  # 1 kHz: the step of both models
# Stiff contacts: a 4 ms time constant, critically damped; the robot sinks 5 µm. With MuJoCo's
# default (20 ms) it sinks 0.13 mm, rolls on a radius 0.4 % short and laps 39 ms early.
CONTACT_SOLREF = "0.004 1"
WHEEL_MASS_KG = 0.04  # each wheel's share of the robot's mass (the mission gives only the total)
CASTER_RADIUS_M = 0.01
CASTER_OFFSET_M = 0.06  # the casters' distance ahead of and behind the axle
# The paper model's equalities: the shortest time constant MuJoCo accepts at this step (two
# steps) and an impedance near 1, so that the constraints are as stiff as the engine allows.
EQUALITY_SOLREF = "0.002 1"
EQUALITY_SOLIMP = "0.9999 0.9999 0.001"


# A number as MJCF text: the shortest form that reads back as the same double.
def _f(value: float) -> str:
    return repr(float(value))


# Several numbers as one MJCF attribute value.
def _fs(values: tuple[float, ...]) -> str:
    return " ".join(_f(v) for v in values)


@dataclass(frozen=True)
class DiffDriveBodies:
    """How the mission's mass properties are split between the chassis and the two wheels."""

    chassis_mass_kg: float
    chassis_inertia_kgm2: tuple[float, float, float]  # about x (forward), y (left), z (up)
    wheel_mass_kg: float
    wheel_inertia_kgm2: tuple[float, float, float]  # about x, y (the axle), z


# Chassis and wheel masses and inertias whose sums are the mission's mass and yaw inertia.
def diff_drive_bodies(robot: Robot) -> DiffDriveBodies:
    half = robot.track_width_m / 2
    spin = robot.wheel_inertia_kgm2
    # a disc: the same inertia about x and z, so a spinning wheel adds the same yaw inertia at
    # every angle; each wheel adds its own yaw inertia and its mass at l/2 from the axle midpoint
    wheel = (spin / 2, spin, spin / 2)
    yaw = robot.inertia_kgm2 - 2 * (wheel[2] + WHEEL_MASS_KG * half**2)
    if yaw <= 0 or robot.mass_kg <= 2 * WHEEL_MASS_KG:
        raise ValueError("the mission's robot is lighter than its wheels")
    # pitch and roll inertias do not enter the planar motion; equal ones make a valid tensor
    return DiffDriveBodies(robot.mass_kg - 2 * WHEEL_MASS_KG, (yaw, yaw, yaw), WHEEL_MASS_KG, wheel)


# The MJCF of a differential-drive robot at pose (x, y, heading), its axle midpoint (the centre
# of mass, as the planner's model has it) at the wheel radius above the floor; actuators "right"
# and "left" apply torque to the wheel hinges, positive driving the robot forward.
def diff_drive_xml(robot: Robot, x: float, y: float, heading: float) -> str:
    r, half = robot.wheel_radius_m, robot.track_width_m / 2
    b = diff_drive_bodies(robot)
    # The right wheel is at −y (the robot faces +x). Hinge axis +y: a positive rate rolls the
    # wheel forward. Sphere tyres touch the floor at one point below the axle whatever the tilt.
    wheels = "".join(
        f"""
      <body name="wheel_{side}" pos="0 {_f(sign * half)} 0">
        <joint name="wheel_{side}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{_f(b.wheel_mass_kg)}"
                  diaginertia="{_fs(b.wheel_inertia_kgm2)}"/>
        <geom name="tyre_{side}" type="sphere" size="{_f(r)}" friction="1 0 0" condim="3"
              solref="{CONTACT_SOLREF}"/>
      </body>"""
        for side, sign in (("right", -1), ("left", 1))
    )
    # Ball casters fixed to the chassis, touching the floor: with the centre of mass on the axle
    # nothing else holds the chassis level. Priority 1 makes their contacts take the caster's
    # parameters: one normal direction (condim 1), no friction, so they neither drag nor steer.
    casters = "".join(
        f"""
      <geom name="caster_{name}" type="sphere" size="{_f(CASTER_RADIUS_M)}"
            pos="{_f(dx)} 0 {_f(CASTER_RADIUS_M - r)}" friction="0 0 0" condim="1" priority="1"
            solref="{CONTACT_SOLREF}"/>"""
        for name, dx in (("rear", -CASTER_OFFSET_M), ("front", CASTER_OFFSET_M))
    )
    # explicit <inertial> elements: the geoms add no mass
    return f"""
<mujoco model="diff_drive">
  <option timestep="{_f(TIMESTEP_S)}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" friction="1 0 0" solref="{CONTACT_SOLREF}"/>
    <body name="chassis" pos="{_f(x)} {_f(y)} {_f(r)}" euler="0 0 {_f(heading)}">
      <freejoint/>
      <inertial pos="0 0 0" mass="{_f(b.chassis_mass_kg)}"
                diaginertia="{_fs(b.chassis_inertia_kgm2)}"/>{casters}{wheels}
    </body>
  </worldbody>
  <actuator>
    <motor name="right" joint="wheel_right" gear="1"/>
    <motor name="left" joint="wheel_left" gear="1"/>
  </actuator>
</mujoco>
"""


# The MJCF of the paper's model: chain i is a hinge θi about the circle's centre carrying the
# inertia Ii, and on it a slide ri along the arm carrying the point mass mi, so the kinetic
# energy is ½ Σ mi (ri'² + ri² θi'²) + ½ Σ Ii θi'² (the paper's Eq. 3.3 as design.md restates it).
def paper_xml(mission: Mission) -> str:
    rb = mission.robot
    big_r, ell = mission.path.radius_m, rb.track_width_m
    cx, cy = mission.path.centre_m
    # The reference configuration: both masses on the arm's x axis, l apart, the slides' `ref`
    # equal to that distance so that a slide reads r itself. MuJoCo's equalities hold a joint at
    # its reference value plus polycoef[0], and a tendon at its reference length plus
    # polycoef[0]: with polycoef 0 they say r1 = R and |p2 − p1| = l.
    refs = (big_r, big_r - ell)
    chains = "".join(
        f"""
    <body name="arm{i}" pos="{_f(cx)} {_f(cy)} 0">
      <joint name="th{i}" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{_fs((inertia, inertia, inertia))}"/>
      <body name="mass{i}" pos="{_f(ref)} 0 0">
        <joint name="r{i}" type="slide" axis="1 0 0" ref="{_f(ref)}"/>
        <inertial pos="0 0 0" mass="{_f(mass)}" diaginertia="1e-12 1e-12 1e-12"/>
        <site name="p{i}"/>
      </body>
    </body>"""
        for i, mass, inertia, ref in zip((1, 2), rb.masses_kg, rb.inertias_kgm2, refs, strict=True)
    )
    # RK4: the motion is smooth and contact-free, and a first-order step drifts by mrad here
    return f"""
<mujoco model="paper">
  <option timestep="{_f(TIMESTEP_S)}" integrator="RK4" gravity="0 0 0"/>
  <worldbody>{chains}
  </worldbody>
  <tendon>
    <spatial name="spacing">
      <site site="p1"/>
      <site site="p2"/>
    </spatial>
  </tendon>
  <equality>
    <joint name="circle" joint1="r1" polycoef="0 0 0 0 0"
           solref="{EQUALITY_SOLREF}" solimp="{EQUALITY_SOLIMP}"/>
    <tendon name="spacing" tendon1="spacing" polycoef="0 0 0 0 0"
            solref="{EQUALITY_SOLREF}" solimp="{EQUALITY_SOLIMP}"/>
  </equality>
</mujoco>
"""
