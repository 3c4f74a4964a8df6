"""A world as a MuJoCo model (MJCF XML): the one contract both emulators' physics read.

The robot starts at the origin heading +x: a chassis on a free joint, two driven wheels on hinge
joints at +-track/2 (left at +y), each a sphere of its true radius (a crowned tyre: one contact
point, so the rolling radius is the radius), frictionless caster balls, a floor plane and the
world's low-friction patches. Contacts are stiff (solref = contact_timeconst, 2 ms by default,
twice the step: MuJoCo's default soft contact lets the tyre sink ~0.4 mm, a 0.7 % smaller
rolling radius, and a 4 ms one left the figure-eight 2 mm off the ideal plant's path).

Each motor is a DC motor: torque = G u - B w - F sgn(w) on its hinge (u the duty past the dead
band, w the wheel's rate relative to the chassis): `motor_<side>` actuators with gear G take u,
the joint's damping is B (back-EMF, integrated implicitly) and its frictionloss F (Coulomb). G, B
and F make the loaded straight-line motion that of the ideal plant: time constant tau = J / B and
speed K per unit duty, with J = wheel inertia + (mass / 2) r^2 the inertia one wheel drives.

What the physics loop needs besides the model travels in <custom> numerics: `uk_deadband`
(left, right duty), `uk_tyre_sink` (left, right, m: tyre size = rolling radius + sink),
`uk_counts_per_rev` and `uk_encoder_polarity` (left, right). Body, joint and actuator names are
fixed (chassis, wheel_left/right, hinge_left/right, motor_left/right). Pure.
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.errors import InputError
from uktool.world.model import Patch, World

SIDES = ("left", "right")
ANTI_TIP_GAP_M = 0.0  # the second ball touches too: a chassis balanced on its axle stays level


@dataclass(frozen=True)
class Motor:
    """One wheel's DC motor as MuJoCo constants (see the module doc)."""

    gear_nm_per_duty: float  # G
    damping_nms: float  # B
    frictionloss_nm: float  # F
    deadband_duty: float


# The motor constants of both wheels (left, right).
def motors(w: World) -> tuple[Motor, Motor]:
    out = []
    for i in (0, 1):
        r = w.wheel_radius_m[i]
        inertia = w.wheel_inertia_kgm2 + 0.5 * w.mass_kg * r * r
        damping = inertia / w.time_constant_s[i]
        gear = w.gain_radps_per_duty * w.motor_gain[i] * damping
        out.append(Motor(gear, damping, w.friction_radps[i] * damping, w.deadband_duty[i]))
    return (out[0], out[1])


# Numbers with enough digits to round-trip through the XML.
def _f(*values: float) -> str:
    return " ".join(f"{v:.12g}" for v in values)


# The chassis' inertia about its own centre of mass (whole robot's yaw inertia less the wheels').
def _chassis_inertia(w: World) -> tuple[float, float, float]:
    half = w.track_width_m / 2
    wheels_yaw = sum(w.wheel_mass_kg * (half * half + r * r / 4) for r in w.wheel_radius_m)
    chassis_mass = w.mass_kg - 2 * w.wheel_mass_kg
    ox, oy = w.com_offset_m
    izz = w.yaw_inertia_kgm2 - wheels_yaw - chassis_mass * (ox * ox + oy * oy)
    if izz <= 1e-7:
        raise InputError(
            w.source,
            "yaw_inertia",
            f"too small for the wheels and the centre-of-mass offset, got {w.yaw_inertia_kgm2}",
        )
    # a flat chassis: roll and pitch inertia half the yaw's each, a hair more so that the
    # printed values keep MuJoCo's A + B >= C after rounding to 12 digits
    flat = izz * (0.5 + 1e-9)
    return (flat, flat, izz)


# Caster balls: the world's, plus a raised anti-tip ball on the other side if all are on one.
def _caster_geoms(w: World, axle_z_m: float) -> list[str]:
    rc = w.caster_radius_m
    geoms = []
    balls = [(x, y, 0.0) for x, y in w.casters_m]
    if all(x < 0 for x, _y in w.casters_m) or all(x > 0 for x, _y in w.casters_m):
        x0 = w.casters_m[0][0]
        balls.append((-x0, 0.0, ANTI_TIP_GAP_M))
    for i, (x, y, gap) in enumerate(balls):
        z = rc - axle_z_m + gap
        geoms.append(
            f'<geom name="caster{i}" type="sphere" size="{_f(rc)}" pos="{_f(x, y, z)}" '
            'mass="0" condim="1" friction="0 0 0" priority="2"/>'
        )
    return geoms


# One wheel body: hinge (back-EMF damping, Coulomb friction), inertia, crowned tyre.
def _wheel_body(w: World, i: int, axle_z_m: float, m: Motor, sink_m: float) -> str:
    side = SIDES[i]
    r = w.wheel_radius_m[i] + sink_m
    y = w.track_width_m / 2 if side == "left" else -w.track_width_m / 2
    iw = w.wheel_inertia_kgm2
    joint = (
        f'<joint name="hinge_{side}" type="hinge" axis="0 1 0" damping="{_f(m.damping_nms)}" '
        f'frictionloss="{_f(m.frictionloss_nm)}"/>'
    )
    inertial = (
        f'<inertial pos="0 0 0" mass="{_f(w.wheel_mass_kg)}" '
        f'diaginertia="{_f(iw / 2, iw, iw / 2)}"/>'
    )
    tyre = (
        f'<geom name="tyre_{side}" type="sphere" size="{_f(r)}" '
        f'friction="{_f(w.tyre_friction)} 0.001 0.0001" condim="3" mass="0"/>'
    )
    return (
        f'<body name="wheel_{side}" pos="{_f(0, y, r - axle_z_m)}">{joint}{inertial}{tyre}</body>'
    )


# A low-friction patch: a thin box whose top is 0.1 mm above the floor (its friction wins).
def _patch_geom(i: int, p: Patch) -> str:
    centre = _f((p.x_m[0] + p.x_m[1]) / 2, (p.y_m[0] + p.y_m[1]) / 2, -0.0049)
    half = _f((p.x_m[1] - p.x_m[0]) / 2, (p.y_m[1] - p.y_m[0]) / 2, 0.005)
    return (
        f'<geom name="patch{i}" type="box" pos="{centre}" size="{half}" '
        f'friction="{_f(p.friction)} 0.001 0.0001" priority="1" condim="3"/>'
    )


# The <custom> numerics the physics loop reads besides the model.
def _numerics(w: World, sink_m: tuple[float, float]) -> list[str]:
    pol = w.encoder_polarity
    return [
        f'<numeric name="uk_tyre_sink" data="{_f(*sink_m)}"/>',
        f'<numeric name="uk_deadband" data="{_f(*w.deadband_duty)}"/>',
        f'<numeric name="uk_counts_per_rev" data="{w.counts_per_rev}"/>',
        f'<numeric name="uk_encoder_polarity" data="{pol[0]} {pol[1]}"/>',
    ]


# The MJCF XML of a world. `sink_m` (left, right) enlarges each tyre by the depth it sinks into
# the floor under the robot's weight, so that its rolling radius is the world's radius
# (physics.world_xml measures it).
def mjcf_xml(w: World, sink_m: tuple[float, float] = (0.0, 0.0)) -> str:
    axle_z = (sum(w.wheel_radius_m) + sum(sink_m)) / 2
    chassis_mass = w.mass_kg - 2 * w.wheel_mass_kg
    ixx, iyy, izz = _chassis_inertia(w)
    ox, oy = w.com_offset_m
    motor = motors(w)
    wheels = [_wheel_body(w, i, axle_z, motor[i], sink_m[i]) for i in (0, 1)]
    patches = [_patch_geom(i, p) for i, p in enumerate(w.patches)]
    actuators = [
        f'<motor name="motor_{side}" joint="hinge_{side}" gear="{_f(motor[i].gear_nm_per_duty)}"/>'
        for i, side in enumerate(SIDES)
    ]
    mu = _f(w.tyre_friction)
    nl = "\n    "
    return f"""<mujoco model="uktool world ({w.source})">
  <option timestep="{_f(w.timestep_s)}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default><geom solref="{_f(w.contact_timeconst_s)} 1" margin="0"/></default>
  <custom>
    {nl.join(_numerics(w, sink_m))}
  </custom>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1" friction="{mu} 0.001 0.0001" condim="3"/>
    {nl.join(patches)}
    <body name="chassis" pos="0 0 {_f(axle_z)}">
      <freejoint name="chassis"/>
      <inertial pos="{_f(ox, oy, 0)}" mass="{_f(chassis_mass)}" diaginertia="{_f(ixx, iyy, izz)}"/>
      {nl.join(_caster_geoms(w, axle_z))}
      {nl.join(wheels)}
    </body>
  </worldbody>
  <actuator>
    {nl.join(actuators)}
  </actuator>
</mujoco>
"""
