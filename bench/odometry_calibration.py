"""Odometry calibration (UMBmark) measured in truth, on the MuJoCo world.

    .venv/bin/python bench/odometry_calibration.py [--target python|avr] [--runs N] [--side M]
        [--case NAME ...]

For each case (true wheel radii and track off the nominal ones, with and without the motors 20 %
apart): the circle flown with the nominal geometry (before), `uktool calibrate odometry` from
the truth of its squares and straight, then the circle and the figure-eight flown with the
calibrated robot file (after). Prints the true lap error and the true path error max of each.
Required after calibration: lap <= 0.3 %, path <= 10 mm on the circle and <= 20 mm on the
figure-eight; before, the circle's lap >= 3 % off (the geometry cases; the emulated world is
noise-free, so one run per direction is the default).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# One case: before, the calibration, after; one printed line each.
def run_case(target: str, case, side_m: float, runs: int) -> None:
    from uktool.trial import odometry as trial

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        m = trial.write_missions(tmp)
        t0 = time.perf_counter()
        before = trial.fly(target, case, m.circle, m, tmp, "before")
        fit = trial.calibrate(target, case, m, tmp, side_m, runs, 1.0)
        circle = trial.fly(target, case, m.circle, m, tmp, "after-circle")
        eight = trial.fly(target, case, m.eight, m, tmp, "after-eight")
        a = fit["after"]
        print(
            f"{target:6} {case.name:30} before: circle lap {before['lap_time_error_pct']:+7.3f} %,"
            f" path {1e3 * before['path_error_max_m']:6.1f} mm | calibrated radii "
            f"{1e3 * a['wheel_radius']['left']:.3f}/{1e3 * a['wheel_radius']['right']:.3f} mm, "
            f"track {1e3 * a['track_width']:.2f} mm | after: circle lap "
            f"{circle['lap_time_error_pct']:+6.3f} %, path {1e3 * circle['path_error_max_m']:5.2f}"
            f" mm; figure-eight lap {eight['lap_time_error_pct']:+6.3f} %, path "
            f"{1e3 * eight['path_error_max_m']:5.2f} mm ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )


# Parse the command line.
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", choices=("python", "avr"), default="python")
    parser.add_argument("--runs", type=int, default=1, help="squares per direction")
    parser.add_argument("--side", type=float, default=1.0, help="side of the squares, m")
    parser.add_argument("--case", action="append", help="only these cases (by name)")
    return parser.parse_args(argv)


# Run every case.
def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(ROOT / "host"))
    from uktool.trial.odometry import CASES, Case

    args = parse_args(argv)
    everything = (Case("nominal"), *CASES)  # the nominal robot first: what is left without error
    cases = [c for c in everything if not args.case or c.name in args.case]
    for case in cases:
        run_case(args.target, case, args.side, args.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
