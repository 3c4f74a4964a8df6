"""The truth world on simavr: the real firmware flies the circle on its nominal world, once on its
MuJoCo model (`physics: mujoco`, uk_sim --mjcf) and once on the ideal plant with the same geometry
(`physics: ideal`), both writing the truth CSV (--world-truth).

The requirement: the true path differs from the ideal plant's by at most 1.5 mm at equal ticks
and the lap (the heading passing 2 pi, interpolated) by at most 0.05 %. Two flights on the same
world in which the firmware ticked in the same plant steps must write identical truth files (the
host's timing can move a tick: a RUN handled just as the first tick falls due delays it, seen
0.39 ms, and that run really is another one; otherwise every tick starts on the same cycle of its
period, the firmware waiting for it in idle sleep, hal::await_tick). The runs print `figure:`
lines with what they measured. The figure-eight on simavr (and every figure of the requirement on
both targets, in full) is bench/truth_accuracy.py's: a full figure-eight costs the suite a minute
of simavr.

Measured here (Debian 12, mujoco 4.1.0): circle 0.19 mm apart at equal ticks, lap +0.0004 %.
Both engines load the model and rest state of uktool.world.physics.world_xml (tyres sized to roll
at the world's radius, both caster balls on the floor); before that the tyres' sink (rolling radius
0.05 % short) and a chassis pitching on its axle (seen by the hinge encoders) put the paths 2.2 and
3.1 mm apart."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import ROOT, avr_unavailable
from tests.world.truth_runs import fly
from uktool.mission.load import load_mission
from uktool.sim.plant import PlantParams
from uktool.world.truth import TruthRow, read_truth, runs

pytestmark = pytest.mark.avr

CIRCLE = ROOT / "examples" / "circle.yaml"


# The first 5 s of examples/circle.yaml (the flights that must repeat exactly need not be long).
@pytest.fixture(scope="module")
def circle_start(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mission") / "circle-start.yaml"
    text = CIRCLE.read_text()
    assert "duration: 26.0" in text
    path.write_text(text.replace("duration: 26.0", "duration: 5.0"))
    return path


PATH_MM = 1.5  # the requirement
LAP_PCT = 0.05
PLANT_STEP_CYCLES = 1600  # the harness's plant timer: 100 us at 16 MHz


@dataclass(frozen=True)
class Flight:
    """One flight's truth rows (its single run), truth file, harness stats and the timing of the
    run's control ticks: the plant steps in which each began and ended, counted from the first's."""

    rows: list[TruthRow]
    truth_path: Path
    stats: dict
    ticks: list[tuple[int, int]]


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    """fly(mission, physics, n=0): the n-th flight of a mission on its nominal world (cached)."""
    from uktool.sim import avr

    why = avr_unavailable()
    if why:
        pytest.skip(f"avr target: {why}")
    avr.build()
    why = avr.mujoco_missing()
    if why:
        pytest.skip(why)
    done: dict[tuple[str, str, int], Flight] = {}

    def fly(mission: Path, physics: str, n: int = 0) -> Flight:
        key = (mission.stem, physics, n)
        if key not in done:
            done[key] = _fly(
                tmp_path_factory.mktemp(f"{mission.stem}-{physics}-{n}"), mission, physics
            )
        return done[key]

    return fly


# Upload and run `mission` on simavr over its nominal world with `physics`; its truth.
def _fly(workdir: Path, mission: Path, physics: str) -> Flight:
    from uktool.sim.avr import AvrRobot, default_firmware

    world = workdir / "world.yaml"
    world.write_text(f"physics: {physics}\nmission: {mission}\n")
    truth, tick_log = workdir / "truth.csv", workdir / "ticks.txt"
    plant = PlantParams.from_robot(load_mission(mission).robot)
    with AvrRobot(
        default_firmware(),
        plant=plant,
        eeprom_path=workdir / "eeprom.bin",
        world=world,
        world_truth_path=truth,
        extra_args=("--tick-log", str(tick_log)),
    ) as robot:
        fly(robot.url, mission, workdir, "run")  # as uktool upload and run do, in this process
    by_run = runs(read_truth(truth))
    assert list(by_run) == [1]
    rows = by_run[1]
    assert [r.tick for r in rows] == list(range(len(rows)))
    return Flight(rows, truth, robot.stats(), run_ticks(tick_log, len(rows) - 1))


# The timing of a run's `n` ticks in a uk_sim --tick-log, in plant steps (1,600 cycles from cycle
# 0): the first is the first tick that does a run's work (an idle tick takes under 200 cycles, a
# run's over 1,000). The plant sees a tick's work (the truth row, the new duty) only at its steps.
def run_ticks(path: Path, n: int) -> list[tuple[int, int]]:
    ticks = [tuple(int(v) for v in line.split()[:2]) for line in path.read_text().splitlines()]
    first = next(i for i, (_rise, high) in enumerate(ticks) if high > 500)
    run = ticks[first : first + n]
    assert len(run) == n
    base = run[0][0] // PLANT_STEP_CYCLES
    return [
        (rise // PLANT_STEP_CYCLES - base, (rise + high) // PLANT_STEP_CYCLES - base)
        for rise, high in run
    ]


# The largest distance between the two true paths at equal ticks, mm.
def path_mm(a: list[TruthRow], b: list[TruthRow]) -> float:
    assert len(a) == len(b)
    return 1e3 * max(math.hypot(p.x_m - q.x_m, p.y_m - q.y_m) for p, q in zip(a, b, strict=True))


# When the heading first passes 2 pi (interpolated between ticks), s.
def lap_s(rows: list[TruthRow]) -> float:
    for r0, r1 in itertools.pairwise(rows):
        if r0.heading_rad < 2 * math.pi <= r1.heading_rad:
            frac = (2 * math.pi - r0.heading_rad) / (r1.heading_rad - r0.heading_rad)
            return r0.t_s + frac * (r1.t_s - r0.t_s)
    raise AssertionError("the heading never passed 2 pi")


# Simulated seconds per wall-clock second and per CPU second of the harness, and the share of
# its CPU time spent in mj_step.
def speed(stats: dict) -> tuple[float, float, float]:
    physics = stats["physics"]["cpu_s"] / stats["cpu_time_s"]
    return stats["realtime_ratio"], stats["sim_time_s"] / stats["cpu_time_s"], physics


@pytest.mark.timeout(1200)
def test_circle_on_mujoco_matches_the_ideal_plant_and_repeats_exactly(flights, circle_start):
    mj, ideal = flights(CIRCLE, "mujoco"), flights(CIRCLE, "ideal")
    lap_mj, lap_ideal = lap_s(mj.rows), lap_s(ideal.rows)
    lap_pct = 100 * (lap_mj - lap_ideal) / lap_ideal
    dist = path_mm(mj.rows, ideal.rows)
    print(f"figure: circle on simavr, true lap mujoco {lap_mj:.4f} s, ideal {lap_ideal:.4f} s")
    print(f"figure: circle on simavr, lap mujoco vs ideal {lap_pct:+.4f} %")
    print(f"figure: circle on simavr, true path mujoco vs ideal max {dist:.3f} mm at equal ticks")
    for name, f in (("mujoco", mj), ("ideal", ideal)):
        wall, cpu, physics = speed(f.stats)
        print(
            f"figure: circle on simavr, {name} plant {f.stats['sim_time_s']:.1f} s simulated: "
            f"{wall:.2f} x real time, {cpu:.2f} simulated s per CPU s, "
            f"mj_step {100 * physics:.1f} % of the CPU ({f.stats['physics']['steps']} steps)"
        )
    assert abs(lap_pct) <= LAP_PCT
    assert dist <= PATH_MM
    assert mj.stats["plant"] == "mujoco" and mj.stats["physics"]["resets"] == 0
    assert ideal.stats["plant"] == "ideal"
    # MuJoCo costs the harness little: at most one mj_step per simulated ms (seen: ~4 % of its CPU)
    assert mj.stats["physics"]["steps"] <= 1000 * mj.stats["sim_time_s"]
    assert speed(mj.stats)[2] <= 0.15
    same_world_same_truth(flights, circle_start)


# Two flights on the same world in which the firmware ticked alike write identical truth (in the
# circle's test, so that one worker flies every circle flight). A flight whose RUN the device
# handled just as a tick fell due ticks one tick later throughout; it may be any of them, the
# first too, so each new flight is compared with every earlier one.
def same_world_same_truth(flights, mission: Path) -> None:
    flown = [flights(mission, "mujoco", 0)]
    pair = None
    for n in range(1, 5):  # a flight whose ticks the host's timing moved is flown again
        second = flights(mission, "mujoco", n)
        pair = next(((m, f) for m, f in enumerate(flown) if f.ticks == second.ticks), None)
        if pair:
            break
        pairs = enumerate(zip(flown[0].ticks, second.ticks, strict=False))
        moved = [i + 1 for i, (a, b) in pairs if a != b]
        print(f"figure: circle on simavr, flight {n}: the host's timing moved ticks {moved[:5]}")
        flown.append(second)
    assert pair is not None, "no two flights ticked alike in five"
    m, first = pair
    same = first.truth_path.read_bytes() == second.truth_path.read_bytes()
    print(f"figure: circle on simavr, mujoco flights {m} and {n}: truth files identical: {same}")
    assert same
    # the robot waited a different time for each RUN (host timing): it was held at rest meanwhile
    assert first.stats["physics"]["held_steps"] > 0
