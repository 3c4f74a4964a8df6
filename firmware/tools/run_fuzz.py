#!/usr/bin/env python3
"""Run the libFuzzer targets for a bounded total time and print one line per target.

Usage: run_fuzz.py --build DIR --seconds N TARGET...
Each target gets N / len(targets) seconds (at least 1) on its own corpus directory, seeded from
DIR/seeds_<target>. Exit status 1 when a target finds a crash; its log is printed.
"""

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path


# Run one target; returns (executions, ok, log text).
def run(build: Path, target: str, seconds: int) -> tuple[int, bool, str]:
    corpus = build / f"corpus_{target}"
    corpus.mkdir(exist_ok=True)
    seeds = build / f"seeds_{target}"
    if seeds.is_dir():
        for f in seeds.iterdir():
            shutil.copy(f, corpus / f.name)
    cmd = [str(build / f"fuzz_{target}"), str(corpus), f"-max_total_time={seconds}",
           "-print_final_stats=1", "-max_len=1024", f"-artifact_prefix={build}/crash_{target}_"]
    proc = subprocess.run(cmd, capture_output=True, text=True, errors="replace")
    log = proc.stdout + proc.stderr
    m = re.search(r"stat::number_of_executed_units:\s*(\d+)", log)
    return (int(m.group(1)) if m else 0), proc.returncode == 0, log


# Command-line entry.
def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", type=Path, required=True)
    ap.add_argument("--seconds", type=int, required=True)
    ap.add_argument("targets", nargs="+")
    args = ap.parse_args()
    each = max(1, args.seconds // len(args.targets))
    failed = False
    for t in args.targets:
        execs, ok, log = run(args.build, t, each)
        print(f"fuzz {t:6s}: {execs} executions in {each} s, {'0 findings' if ok else 'FINDING'}")
        if not ok:
            failed = True
            print(log[-4000:], file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
