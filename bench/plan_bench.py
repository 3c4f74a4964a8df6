"""Wall time of `uktool plan` (whole process, start-up included) against the straightforward way.

The straightforward way (run here with --baseline): derive A and b with sympy at run time,
lambdify them, integrate with scipy's solve_ivp(DOP853, rtol=1e-11) calling numpy.linalg.pinv in
the right-hand side. Both report the same figures so the accuracy can be compared.

    .venv/bin/python bench/plan_bench.py [--runs 5]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))  # ukgen: the symbolic models the baseline derives


# The straightforward planner for the paper case; prints the same JSON fields as `uktool plan`.
def baseline(mission_path: str) -> None:
    import numpy as np
    import sympy as sp
    from scipy.integrate import solve_ivp

    from ukgen.dynamics.derive import constraint_matrices, lagrange
    from ukgen.dynamics.models import paper_spec
    from uktool.mission.load import load_mission

    mission = load_mission(mission_path)
    spec = paper_spec()
    mass, force = lagrange(spec)
    a_mat, b_vec, pos, vel, (zeta, omega) = constraint_matrices(spec)
    args = (spec.coords, spec.rates, spec.params, zeta, omega)
    f_mass, f_force = sp.lambdify(args, mass), sp.lambdify(args, force)
    f_a, f_b = sp.lambdify(args, a_mat), sp.lambdify(args, b_vec)
    f_res = sp.lambdify(args, sp.Matrix(pos + vel))
    rb, sv = mission.robot, mission.solver
    params = (*rb.masses_kg, *rb.inertias_kgm2, mission.path.radius_m, rb.track_width_m)
    gains = (sv.baumgarte_zeta, sv.baumgarte_omega_radps)

    def rhs(t, y):
        q, qd = y[:4], y[4:]
        m = np.array(f_mass(q, qd, params, *gains), dtype=float)
        qf = np.array(f_force(q, qd, params, *gains), dtype=float).ravel()
        a = np.array(f_a(q, qd, params, *gains), dtype=float)
        b = np.array(f_b(q, qd, params, *gains), dtype=float).ravel()
        a_free = np.linalg.solve(m, qf)
        w, v = np.linalg.eigh(m)
        m_is = v @ np.diag(w**-0.5) @ v.T
        return np.concatenate([qd, a_free + m_is @ np.linalg.pinv(a @ m_is) @ (b - a @ a_free)])

    st = mission.initial_state
    y0 = np.array(st.q + st.qd)
    lap = lambda t, y: y[1] - y0[1] - 2 * math.pi  # noqa: E731
    t_eval = np.arange(math.floor(mission.duration_s * mission.sample_rate_hz) + 1) / 100.0
    sol = solve_ivp(
        rhs,
        (0, mission.duration_s),
        y0,
        method="DOP853",
        rtol=sv.rtol,
        atol=sv.atol,
        t_eval=t_eval,
        events=lap,
    )
    r1, r2, th1d, th2d = sol.y[0], sol.y[2], sol.y[5], sol.y[7]
    res = np.array(
        [
            np.array(f_res(sol.y[:4, i], sol.y[4:, i], params, *gains), dtype=float)
            for i in range(sol.y.shape[1])
        ]
    )[..., 0]
    out = {
        "duration_s": float(sol.t[-1]),
        "lap_time_s": float(sol.t_events[0][0]),
        "samples": len(sol.t),
        "wheels": {
            "right": {
                "speed_min_mps": float((r1 * th1d).min()),
                "speed_max_mps": float((r1 * th1d).max()),
            },
            "left": {
                "speed_min_mps": float((r2 * th2d).min()),
                "speed_max_mps": float((r2 * th2d).max()),
            },
        },
        "residual_max": {
            "position": float(np.abs(res[:, :2]).max()),
            "velocity": float(np.abs(res[:, 2:]).max()),
        },
    }
    print(json.dumps(out))


# Run a command `runs` times; returns (wall times in s, parsed JSON of the last run).
def timed(cmd: list[str], runs: int) -> tuple[list[float], dict]:
    walls, out = [], ""
    for _ in range(runs):
        start = time.perf_counter()
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
        walls.append(time.perf_counter() - start)
        out = done.stdout
    return walls, json.loads(out)


# Error figures of a paper-case result against the exact answer.
def paper_errors(data: dict) -> dict:
    w = data["wheels"]
    speed_err = max(abs(w["right"][k] - 0.125) for k in ("speed_min_mps", "speed_max_mps"))
    speed_err = max(
        speed_err, *(abs(w["left"][k] - 0.075) for k in ("speed_min_mps", "speed_max_mps"))
    )
    return {
        "wheel_speed_err_mps": speed_err,
        "lap_time_err_s": abs(data["lap_time_s"] - 2 * math.pi / 0.25),
        "max_abs_phi": data["residual_max"]["position"],
    }


# Print a line of figures.
def report(label: str, walls: list[float]) -> float:
    med = statistics.median(walls)
    print(f"{label:<44} median {med:6.3f} s   min {min(walls):6.3f} s   ({len(walls)} runs)")
    return med


# Measure and print everything.
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--baseline", metavar="MISSION", help=argparse.SUPPRESS)
    opts = parser.parse_args()
    if opts.baseline:
        baseline(opts.baseline)
        return
    exe = Path(sys.executable).with_name("uktool")
    uk = [str(exe)] if exe.exists() else [sys.executable, "-m", "uktool"]
    env_note = os.cpu_count()
    print(f"plan benchmark ({env_note} CPUs), whole processes with start-up")
    base_w, base = timed(
        [sys.executable, __file__, "--baseline", "examples/circle.yaml"], max(1, opts.runs // 2)
    )
    ours_w, ours = timed([*uk, "plan", "examples/circle.yaml", "--json"], opts.runs)
    eight_w, eight = timed(
        [*uk, "plan", "examples/figure-eight.yaml", "--json"], max(1, opts.runs // 2)
    )
    b = report("baseline: sympy + lambdify + solve_ivp + pinv", base_w)
    o = report("uktool plan examples/circle.yaml --json", ours_w)
    report("uktool plan examples/figure-eight.yaml --json", eight_w)
    print(f"speed-up on the paper case: {b / o:.2f}x (requirement: >= 5x)")
    for label, data in (("baseline", base), ("uktool  ", ours)):
        e = paper_errors(data)
        print(
            f"accuracy {label}: wheel speed err {e['wheel_speed_err_mps']:.2e} m/s, lap time "
            f"err {e['lap_time_err_s']:.2e} s, max |phi| {e['max_abs_phi']:.2e} m"
        )
    print(
        f"figure-eight: {eight['duration_s']:.3f} s planned, lap {eight['lap_time_s']:.6f} s, "
        f"{eight['samples']} samples, feasible {eight['feasible']}"
    )


if __name__ == "__main__":
    main()
