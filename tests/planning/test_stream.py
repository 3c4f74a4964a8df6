"""The plan as a stream (issue 19, item 3): the same numbers as the whole profile, a bounded memory.

PlanStream integrates in pieces of about CHUNK_SPAN_S seconds (each paused at a step's end and
resumed with its step size: the steps of one call) and yields the samples in chunks; `plan`
joins them, `plan_summary` reduces them to the summary and the CSV without holding them.
"""

from __future__ import annotations

import itertools
import subprocess
import sys

import numpy as np
import pytest

from tests.examples import mission_with
from uktool.planning import planner
from uktool.planning.dynamics.integrate import dop853, dop853_chunks
from uktool.planning.planner import PlanStream, build_case, integrate_case, plan, sample

# Missions that take every path through the integration: a paper-model circle, a cruise long
# enough to be cut in two halves (SPLIT_MIN_S: its second half from a forked worker), a spline
# restarted at its knots, and a trapezoid on an ellipse.
MISSIONS = {
    "paper": lambda: mission_with("circle"),
    "split cruise": lambda: mission_with(
        "figure-eight", laps=None, duration=660.0, speed__speed=0.2
    ),
    "spline": lambda: mission_with("waypoints"),
    "ellipse": lambda: mission_with("ellipse"),
}


def test_paused_integration_takes_the_steps_of_one_call():
    case, _ = build_case(mission_with("figure-eight"))
    whole = dop853(case.rhs, 0.0, case.y0, 30.0, 1e-10, 1e-12, 2.0)
    parts = list(dop853_chunks(case.rhs, 0.0, case.y0, 30.0, 1e-10, 1e-12, 2.0, span=3.0))
    assert len(parts) >= 8  # ~3 s each
    assert all(a.t_end == b.t_start[0] for a, b in itertools.pairwise(parts))
    assert np.array_equal(np.concatenate([p.t_start for p in parts]), whole.t_start)
    assert np.array_equal(np.concatenate([p.h for p in parts]), whole.h)
    assert np.array_equal(parts[-1].y_end, whole.y_end) and parts[-1].t_end == whole.t_end


@pytest.mark.parametrize("name", sorted(MISSIONS))
def test_the_streamed_plan_is_the_whole_one_bit_for_bit(name):
    mission = MISSIONS[name]()
    case, duration = build_case(mission)
    sv = mission.solver
    pieces = integrate_case(case, duration, sv.rtol, sv.atol, sv.max_step_s, sv.method)
    stream = PlanStream(mission)
    chunks = list(stream)
    t = np.concatenate([c.t for c in chunks])
    assert len(t) == stream.samples and t[0] == 0.0
    assert np.array_equal(t, np.arange(stream.samples) / mission.sample_rate_hz)
    assert all(len(c.t) == planner.CHUNK_SAMPLES for c in chunks[:-1])
    expected = sample(pieces, t)
    assert np.array_equal(np.concatenate([np.hstack([c.q, c.qd]) for c in chunks]), expected)
    joined = plan(mission)
    assert np.array_equal(joined.q, expected[:, : case.n])
    assert joined.lap_time_s == stream.lap_time_s
    if case.lap_index is not None:
        target = case.y0[case.lap_index] + case.lap_span
        hits = [p.first_crossing(case.lap_index, target) for p in pieces]
        assert joined.lap_time_s == next((h for h in hits if h is not None), None)


def test_summary_and_csv_from_the_stream_equal_the_whole_profiles(tmp_path):
    # An infeasible plan (the outer wheel over its speed limit from the cruise on): the
    # violations merged from the chunks are the whole profile's, and so is every figure.
    mission = mission_with("diff-circle", laps=None, duration=80.0, robot__max_wheel_speed=0.1)
    whole = plan(mission)
    assert whole.violations  # what is compared: a violation found in a late chunk too
    planner.write_csv(whole, tmp_path / "whole.csv")
    summary = planner.plan_summary(mission, tmp_path / "streamed.csv")
    assert summary == planner.summarize(whole)
    assert not summary["feasible"]
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["streamed.csv", "whole.csv"]


def test_an_interrupted_plan_leaves_the_old_csv_and_no_temporary_file(tmp_path, monkeypatch):
    out = tmp_path / "profile.csv"
    out.write_text("the previous profile\n")
    added = []

    def failing_add(self, chunk):
        added.append(len(chunk.t))
        if len(added) == 2:  # 6,001 samples: the second of two chunks
            raise KeyboardInterrupt

    monkeypatch.setattr(planner.PlanSummary, "add", failing_add)
    with pytest.raises(KeyboardInterrupt):
        planner.plan_summary(mission_with("figure-eight"), out)
    assert out.read_text() == "the previous profile\n"
    assert [p.name for p in tmp_path.iterdir()] == ["profile.csv"]


# The peak resident memory (MB) of a fresh process planning the diff-circle example for
# `duration` seconds into a summary and a CSV.
def peak_mb(duration: float, csv) -> float:
    code = (
        "import resource, sys\n"
        "from tests.examples import mission_with\n"
        "from uktool.planning.planner import plan_summary\n"
        f"plan_summary(mission_with('diff-circle', laps=None, duration={duration}), sys.argv[1])\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(csv)], check=True, capture_output=True, text=True
    )
    return float(out.stdout.split()[-1])


def test_memory_does_not_grow_with_the_missions_length(tmp_path):
    # Twice as long, both cruises cut in two halves: a whole profile would hold ~22 MB more
    # (34 MB per 1,000 s); the stream holds a chunk at a time whatever the length (measured:
    # 52.9 MB at 650 s, 53.4 MB at 1,950 s).
    short, long = peak_mb(650.0, tmp_path / "a.csv"), peak_mb(1300.0, tmp_path / "b.csv")
    print(f"figure: peak {short:.1f} MB planning 650 s, {long:.1f} MB planning 1,300 s")
    assert long - short <= 5.0
    assert (tmp_path / "b.csv").stat().st_size > 1.9 * (tmp_path / "a.csv").stat().st_size
