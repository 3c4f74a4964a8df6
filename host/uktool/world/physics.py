"""The MuJoCo plant: a world's model stepped with the motor duties, read as encoders and pose.

    plant = MujocoPlant(mjcf_xml(world))
    plant.advance((0.4, 0.4), t_s=0.01)     # duties held since the last call, up to t_s
    plant.counts(0), plant.pose(), plant.slip_mps()

The duties are held constant between calls (they change only at control ticks and stops);
time advances in whole physics steps. The model is the MJCF of mjcf.py: motor torque through
the `motor_<side>` actuators (ctrl = duty past the dead band), back-EMF and Coulomb friction in
the hinge joints. Needs the `mujoco` package (pip install 'uktool[truth]').
"""

from __future__ import annotations

import math
from typing import Any

from uktool.errors import UsageError
from uktool.world.mjcf import mjcf_xml
from uktool.world.model import World
from uktool.world.truth import Pose

TWO_PI = 2.0 * math.pi
REST_SPEED = 1e-4  # m/s or rad/s: below this in every coordinate the robot is at rest (a
# settled robot creeps at ~1e-5 rad/s of pitch; the simavr harness uses the same threshold)
REST_KEY = "rest"  # the keyframe rest_xml adds: the settled state at time 0
SETTLE_S = 1.0
PROBE_DUTY = 0.5  # the straight roll that measures the tyres' rolling radii (world_xml)
SIDES = (
    "left",
    "right",
)  # the robot's rest on the floor is found by this much physics before t = 0


# The Hamilton product a b of two quaternions (w, x, y, z).
def _quat_mul(
    a: tuple[float, float, float, float], b: tuple[float, float, float, float]
) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


# The mujoco module, or a UsageError saying how to install it.
def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise UsageError(
            "physics: mujoco needs the mujoco package: pip install 'uktool[truth]'"
        ) from None
    return mujoco


class MujocoPlant:
    """A world's MuJoCo model and data, stepped in whole physics steps."""

    def __init__(self, xml: str) -> None:
        mj = self._mj = _mujoco()
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        mj.mj_forward(self.model, self.data)
        self.dt_s = float(self.model.opt.timestep)
        self.steps = 0
        self._deadband = self._numeric("uk_deadband")
        self._cpr = int(self._numeric("uk_counts_per_rev")[0])
        self._polarity = [int(p) for p in self._numeric("uk_encoder_polarity")]
        body, joint = mj.mjtObj.mjOBJ_BODY, mj.mjtObj.mjOBJ_JOINT
        self._chassis = mj.mj_name2id(self.model, body, "chassis")
        self._wheel = [mj.mj_name2id(self.model, body, f"wheel_{s}") for s in ("left", "right")]
        hinges = [mj.mj_name2id(self.model, joint, f"hinge_{s}") for s in ("left", "right")]
        self._qpos = [int(self.model.jnt_qposadr[j]) for j in hinges]
        self._qvel = [int(self.model.jnt_dofadr[j]) for j in hinges]
        sink = self._numeric("uk_tyre_sink") if self._has_numeric("uk_tyre_sink") else [0.0, 0.0]
        self._radius = [
            float(
                self.model.geom_size[mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_GEOM, f"tyre_{s}")][
                    0
                ]
            )
            for s in ("left", "right")
        ]
        self._radius = [r - d for r, d in zip(self._radius, sink, strict=True)]  # rolling radii
        self._heading = 0.0
        rest = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_KEY, REST_KEY)
        if rest >= 0:
            mj.mj_resetDataKeyframe(self.model, self.data, rest)
            mj.mj_forward(self.model, self.data)
        else:
            self._settle()

    # Let the robot come to rest on its tyres and casters (SETTLE_S with the motors off), then
    # put it back at the origin, heading +x, wheel angles 0, every velocity 0, time 0: at rest it
    # then stays where it is however long it waits for a RUN, so a run's truth does not depend on
    # when the RUN came.
    def _settle(self) -> None:
        mj = self._mj
        mj.mj_step(self.model, self.data, nstep=round(SETTLE_S / self.dt_s))
        q = self.data.qpos
        q[0] = q[1] = 0.0  # the free joint's x, y (its z, pitch and roll stay settled)
        w, x, y, z = (float(v) for v in q[3:7])
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        unyaw = (math.cos(yaw / 2), 0.0, 0.0, -math.sin(yaw / 2))
        q[3:7] = _quat_mul(unyaw, (w, x, y, z))
        for adr in self._qpos:
            q[adr] = 0.0
        self.data.qvel[:] = 0.0
        self.data.qacc_warmstart[:] = 0.0
        self.data.time = 0.0
        mj.mj_forward(self.model, self.data)

    # Whether the model has a <custom> numeric of that name.
    def _has_numeric(self, name: str) -> bool:
        mj = self._mj
        return bool(mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_NUMERIC, name) >= 0)

    # A <custom> numeric's values.
    def _numeric(self, name: str) -> list[float]:
        mj = self._mj
        i = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_NUMERIC, name)
        adr, size = int(self.model.numeric_adr[i]), int(self.model.numeric_size[i])
        return [float(v) for v in self.model.numeric_data[adr : adr + size]]

    @property
    def t_s(self) -> float:
        """Simulated time of the physics, s."""
        return self.steps * self.dt_s

    # Step with `duty` (left, right, -1..1) held until `t_s` (in whole steps, none if past).
    def advance(self, duty: tuple[float, float], t_s: float) -> None:
        target = math.floor(t_s / self.dt_s + 1e-6)
        n = target - self.steps
        if n <= 0:
            return
        if duty == (0.0, 0.0) and self._at_rest():
            self.steps = target  # a robot at rest with its motors off stays exactly where it is
            return
        for i in (0, 1):
            u, d = duty[i], self._deadband[i]
            self.data.ctrl[i] = math.copysign(max(abs(u) - d, 0.0), u)
        self._mj.mj_step(self.model, self.data, nstep=n)
        self.steps = target

    # True when nothing moves (every velocity below REST_SPEED).
    def _at_rest(self) -> bool:
        return float(abs(self.data.qvel).max()) < REST_SPEED

    # Wheel `w`'s hinge angle (forward positive), rad.
    def angle_rad(self, w: int) -> float:
        return float(self.data.qpos[self._qpos[w]])

    # Wheel `w`'s encoder count: floor(angle x counts_per_rev / 2 pi), negated when wired backwards.
    def counts(self, w: int) -> int:
        return self._polarity[w] * math.floor(self.angle_rad(w) * self._cpr / TWO_PI)

    # The chassis' rotation matrix (row-major 3 x 3) from the free joint's quaternion.
    def _rotation(self) -> Any:
        import numpy as np

        mat = np.zeros(9)
        self._mj.mju_quat2Mat(mat, self.data.qpos[3:7])
        return mat

    # The axle midpoint's position and the chassis' heading (continuous across turns), from the
    # free joint's coordinates: current after a step (xpos and xmat are the step's start).
    def pose(self) -> Pose:
        x, y = float(self.data.qpos[0]), float(self.data.qpos[1])
        m = self._rotation()
        yaw = math.atan2(float(m[3]), float(m[0]))  # the chassis x axis in the world
        turns = round((self._heading - yaw) / TWO_PI)
        self._heading = yaw + TWO_PI * turns
        return Pose(x, y, self._heading)

    # Each wheel's slip: its centre's speed along the chassis heading minus its rim speed, m/s
    # (the centre's velocity from the free joint's: linear in the world, angular in the body).
    def slip_mps(self) -> tuple[float, float]:
        import numpy as np

        m = self._rotation().reshape(3, 3)
        v = np.asarray(self.data.qvel[0:3])
        omega_local = np.asarray(self.data.qvel[3:6])
        forward = m[:, 0]
        out = []
        for w in (0, 1):
            offset = np.asarray(self.model.body_pos[self._wheel[w]])  # in the chassis frame
            v_centre = v + m @ np.cross(omega_local, offset)
            rim = self._radius[w] * float(self.data.qvel[self._qvel[w]])
            out.append(float(v_centre @ forward) - rim)
        return (out[0], out[1])


# The MJCF `xml` with a keyframe "rest" holding the settled state MujocoPlant starts from, for
# a physics loop that loads keyframe 0 instead of settling the robot itself (the simavr harness).
def rest_xml(xml: str) -> str:
    plant = MujocoPlant(xml)
    qpos = " ".join(f"{float(v):.17g}" for v in plant.data.qpos)
    key = f'  <keyframe><key name="{REST_KEY}" time="0" qpos="{qpos}"/></keyframe>\n'
    at = xml.rindex("</mujoco>")
    return xml[:at] + key + xml[at:]


# A world's MJCF as both emulators run it: each tyre enlarged so that its rolling radius is the
# world's radius (the depth it sinks under the robot's weight, corrected by a probe roll), with
# the settled state as the rest keyframe.
def world_xml(w: World) -> str:
    probe = MujocoPlant(mjcf_xml(w))
    mj = probe._mj
    bodies = [mj.mj_name2id(probe.model, mj.mjtObj.mjOBJ_BODY, f"wheel_{s}") for s in SIDES]
    sink = [w.wheel_radius_m[i] - float(probe.data.xpos[bodies[i]][2]) for i in (0, 1)]
    rolled = rolling_radii_m(mjcf_xml(w, (sink[0], sink[1])))
    sink = [sink[i] + w.wheel_radius_m[i] - rolled[i] for i in (0, 1)]
    return rest_xml(mjcf_xml(w, (sink[0], sink[1])))


# Each tyre's rolling radius in a model: the path its wheel centre covers per radian of its hinge
# over a straight roll at PROBE_DUTY (after the start-up transient), m.
def rolling_radii_m(xml: str) -> tuple[float, float]:
    plant = MujocoPlant(xml)
    mj = plant._mj
    bodies = [mj.mj_name2id(plant.model, mj.mjtObj.mjOBJ_BODY, f"wheel_{s}") for s in SIDES]
    plant.advance((PROBE_DUTY, PROBE_DUTY), 0.5)
    path = [0.0, 0.0]
    mj.mj_forward(plant.model, plant.data)
    last = [plant.data.xpos[b][:2].copy() for b in bodies]
    start = [plant.angle_rad(0), plant.angle_rad(1)]
    for k in range(1, 101):
        plant.advance((PROBE_DUTY, PROBE_DUTY), 0.5 + 0.01 * k)
        mj.mj_forward(plant.model, plant.data)
        for i, b in enumerate(bodies):
            here = plant.data.xpos[b][:2].copy()
            path[i] += math.hypot(*(here - last[i]))
            last[i] = here
    turned = [plant.angle_rad(i) - start[i] for i in (0, 1)]
    return (path[0] / turned[0], path[1] / turned[1])
