"""The planner's Udwadia–Kalaba forces and motion against MuJoCo, an engine that shares no code
with it (the models are in tests/planning/mujoco_models.py).

- diff-circle.yaml: the planned wheel torques, applied open loop (no controller) to a MuJoCo
  robot with the mission's mass and inertias, drive it round the planned circle in the planned
  lap time.
- circle.yaml (`model: paper`): the two point masses as MuJoCo bodies under the same two
  constraints follow the planner's θ1(t), θ2(t), also when the pair swings.
"""

from __future__ import annotations

import dataclasses
import math
from functools import cache

import mujoco
import numpy as np
import pytest

from tests.examples import EXAMPLES
from tests.planning.mujoco_models import TIMESTEP_S, diff_drive_xml, paper_xml
from uktool.mission.load import load_mission
from uktool.mission.model import InitialState, Mission, Robot
from uktool.planning.motion import Profile
from uktool.planning.planner import plan

# Tolerances from the figures measured on this check (lap 1.2 ms early, cross-track 1.8 mm,
# θ within 0.005 mrad), with room for other CPUs: 5 ms is 0.75 mm of travel at 0.15 m/s; 5 mm
# is what a robot 0.5 % heavier than planned gives (1 % gives 10 mm); 0.01 mrad is 5 µm at r1.
LAP_TOL_S = 0.005
CROSS_TRACK_TOL_M = 0.005
THETA_TOL_RAD = 1e-5
SETTLE_S = 0.3  # the robot settles on its contacts at rest before the torques start
SWING_RATE_RADPS = 0.40  # θ2' at the start of the swinging case (θ1' stays at 0.25 rad/s)


# The diff-circle mission planned with one sample per MuJoCo step (1 kHz).
@cache
def _diff_circle() -> tuple[Mission, Profile]:
    mission = load_mission(EXAMPLES / "diff-circle.yaml")
    mission = dataclasses.replace(mission, sample_rate_hz=1 / TIMESTEP_S)
    return mission, plan(mission)


@dataclasses.dataclass(frozen=True)
class OpenLoop:
    """What one open-loop lap on MuJoCo measured."""

    lap_s: float | None  # time the axle midpoint first went once round the centre, or None
    cross_track_m: float  # largest | |p − c| − R | up to the lap (or the end of the run)
    position_m: float  # largest distance from the planned position at the same time


# Drive a MuJoCo robot built from `robot` with the planned torques for one lap and a little.
def _open_loop_lap(mission: Mission, prof: Profile, robot: Robot) -> OpenLoop:
    assert prof.left.torque_nm is not None and prof.right.torque_nm is not None
    assert np.abs(prof.qd[0, :5]).max() == 0.0  # the trapezoid starts at rest, as MuJoCo does
    assert prof.lap_time_s is not None and prof.sample_rate_hz == pytest.approx(1 / TIMESTEP_S)
    x0, y0, heading0 = prof.q[0, :3]
    model = mujoco.MjModel.from_xml_string(diff_drive_xml(robot, x0, y0, heading0))
    data = mujoco.MjData(model)
    for _ in range(round(SETTLE_S / TIMESTEP_S)):
        mujoco.mj_step(model, data)
    chassis = model.body("chassis").id
    right, left = model.actuator("right").id, model.actuator("left").id
    steps = round((prof.lap_time_s + 0.3) / TIMESTEP_S)
    pos = np.empty((steps + 1, 2))
    pos[0] = data.xpos[chassis, :2]
    # Step k (from t = k ms) holds the planned torque at t = k ms. The speed law's breakpoint
    # (end of the ramp, 0.75 s) is on this grid, so no step mixes two pieces of the plan;
    # interpolating to the step's midpoint instead gives the step at 0.75 s half the ramp's
    # torque (1e-4 m/s short, the lap 12 ms late).
    for k in range(steps):
        data.ctrl[right] = prof.right.torque_nm[k]
        data.ctrl[left] = prof.left.torque_nm[k]
        mujoco.mj_step(model, data)
        pos[k + 1] = data.xpos[chassis, :2]
    rel = pos - np.asarray(mission.path.centre_m)
    turned = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    turned -= turned[0]
    radial = np.abs(np.hypot(rel[:, 0], rel[:, 1]) - mission.path.radius_m)
    planned = prof.q[: steps + 1, :2]
    gap = np.hypot(*(pos - planned).T)
    done = np.nonzero(turned >= 2 * math.pi)[0]
    if not len(done):
        return OpenLoop(None, float(radial.max()), float(gap.max()))
    k = int(done[0])
    lap = (k - 1 + (2 * math.pi - turned[k - 1]) / (turned[k] - turned[k - 1])) * TIMESTEP_S
    return OpenLoop(float(lap), float(radial[: k + 1].max()), float(gap[: k + 1].max()))


# The planned torques, open loop, take the MuJoCo robot round the circle in the planned time.
def test_planned_torques_drive_a_mujoco_robot_round_the_planned_circle():
    mission, prof = _diff_circle()
    run = _open_loop_lap(mission, prof, mission.robot)
    assert prof.lap_time_s is not None and run.lap_s is not None
    print(
        f"figure: diff-circle open loop on MuJoCo: lap {run.lap_s:.4f} s (planned "
        f"{prof.lap_time_s:.4f} s), cross-track max {run.cross_track_m * 1e3:.2f} mm, "
        f"distance from the planned position max {run.position_m * 1e3:.2f} mm"
    )
    assert run.cross_track_m <= CROSS_TRACK_TOL_M
    assert abs(run.lap_s - prof.lap_time_s) <= LAP_TOL_S


# The check has teeth: a MuJoCo robot 1 % heavier than the one planned for leaves the path.
def test_a_robot_heavier_than_planned_leaves_the_tolerance():
    mission, prof = _diff_circle()
    heavier = dataclasses.replace(mission.robot, mass_kg=mission.robot.mass_kg * 1.01)
    run = _open_loop_lap(mission, prof, heavier)
    print(f"figure: 1 % heavier robot, cross-track max {run.cross_track_m * 1e3:.2f} mm")
    assert run.cross_track_m > CROSS_TRACK_TOL_M


# The paper mission, with θ2' at the start replaced when given.
def _paper_mission(theta2_rate: float | None) -> Mission:
    mission = load_mission(EXAMPLES / "circle.yaml")
    st = mission.initial_state
    assert st is not None
    if theta2_rate is None:
        return mission
    qd = (*st.qd[:3], theta2_rate)
    return dataclasses.replace(mission, initial_state=InitialState(st.q, qd))


# The MuJoCo point masses follow the planned θ1, θ2 for the mission's 26 s, rigid and swinging.
@pytest.mark.parametrize("theta2_rate", [None, SWING_RATE_RADPS], ids=["mission", "swinging"])
def test_paper_point_masses_on_mujoco_follow_the_planned_angles(theta2_rate):
    mission = _paper_mission(theta2_rate)
    prof = plan(mission)
    st = mission.initial_state
    assert st is not None and prof.duration_s == pytest.approx(26.0)
    model = mujoco.MjModel.from_xml_string(paper_xml(mission))
    data = mujoco.MjData(model)
    names = ("r1", "th1", "r2", "th2")  # the planner's coordinate order
    assert prof.coords == names
    for name, q, qd in zip(names, st.q, st.qd, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = q
        data.qvel[model.joint(name).dofadr[0]] = qd
    adr = [model.joint(name).qposadr[0] for name in names]
    per_sample = round(1 / (prof.sample_rate_hz * TIMESTEP_S))
    got = np.empty_like(prof.q)
    got[0] = data.qpos[adr]
    for i in range(1, len(prof.t)):
        for _ in range(per_sample):
            mujoco.mj_step(model, data)
        got[i] = data.qpos[adr]
    assert data.time == pytest.approx(prof.t[-1], abs=1e-9)
    err1 = np.abs(got[:, 1] - prof.q[:, 1]).max()
    err2 = np.abs(got[:, 3] - prof.q[:, 3]).max()
    swing = np.abs(prof.q[:, 3] - prof.q[:, 1]).max()
    print(
        f"figure: paper model on MuJoCo, θ2' {st.qd[3]:.2f} rad/s (swing ±{swing:.3f} rad): "
        f"max |Δθ1| {err1 * 1e3:.5f} mrad, max |Δθ2| {err2 * 1e3:.5f} mrad over 26 s"
    )
    assert err1 <= THETA_TOL_RAD and err2 <= THETA_TOL_RAD
