"""`uktool check` against every wiring fault, one at a time, on both emulated robots.

    .venv/bin/python bench/wiring_check.py [--target python|avr ...] [--fault NAME ...]

For each target and each fault the emulators' plants can inject (and a clean robot), the robot
is started with that fault, `uktool check --json` runs with the answers a person watching the
wheels would give (tests/calibrate/wiring_oracle.py), and for the faults the polarity parameter
can fix, `--fix --yes` and the re-check. Prints one line per case: what the check found, the
polarity it wrote against the one the parameter's definition says is right, the re-check, the
start PWM of each output, the check's wall time. Required (issue 17): every injected fault
diagnosed correctly on both targets.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


# One case: start the robot with `faults`, check (and fix), one printed line; True when right.
def run_case(target: str, faults: tuple[str, ...]) -> bool:
    from tests.calibrate.wiring_oracle import FINDING, FIX_BITS, right_polarity, saw_text
    from tests.conftest import start_robot
    from tests.e2e.test_check import check

    fixable = bool(faults) and all(f in FIX_BITS for f in faults)
    want = right_polarity(faults)
    with tempfile.TemporaryDirectory() as d:
        args = ["--saw", saw_text(faults, 0), "--backup", str(Path(d) / "backup.json")]
        if fixable:
            args += ["--fix", "--yes", "--saw", saw_text(faults, want)]
        plant = {"wiring": ",".join(faults)} if faults else {}
        with start_robot(target, Path(d), name="wc", **plant) as robot:
            t0 = time.monotonic()
            code, doc, _err = check(robot.url, *args)
            wall_s = time.monotonic() - t0
    found = sorted({f["fault"] for f in doc["findings"]})
    expected = sorted({FINDING[f] for f in faults})
    ok = found == expected and all(f["wire_fix"] for f in doc["findings"])
    if fixable:
        ok = ok and doc["polarity_after"] == want and doc["recheck"]["wiring_ok"] and code == 0
    elif faults:
        ok = ok and code == 4 and doc["polarity_after"] is None
    else:
        ok = ok and code == 0
    fix = f"polarity {doc['polarity_after']} (right: {want})" if fixable else "no polarity fix"
    recheck = "re-check clean" if fixable and doc["recheck"]["wiring_ok"] else ""
    starts = " ".join(f"{o}={'/'.join(map(str, v))}" for o, v in doc["start_pwm"].items())
    name = "+".join(faults) or "clean"
    print(
        f"{target:6} {name:24} found {','.join(found) or 'nothing':30} {fix:24} {recheck:14} "
        f"start PWM {starts:24} {wall_s:5.1f} s  {'OK' if ok else 'WRONG'}",
        flush=True,
    )
    return ok


# Every selected case on every selected target; a summary line.
def main() -> int:
    from tests.calibrate.wiring_oracle import FINDING

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--target", action="append", choices=("python", "avr"))
    ap.add_argument("--fault", action="append", choices=sorted(FINDING))
    opts = ap.parse_args()
    cases = [(f,) for f in (opts.fault or FINDING)] + ([] if opts.fault else [()])
    results = [run_case(t, c) for t in (opts.target or ("python", "avr")) for c in cases]
    print(f"diagnosed right: {sum(results)} of {len(results)}")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
