"""Fuzzing figures: the firmware's libFuzzer targets (ASan + UBSan) for a given time each.

    .venv/bin/python bench/fuzz_bench.py [--seconds 120] [--targets frames table]

Targets (firmware/fuzz/): `frames` feeds arbitrary bytes to the device's serial input (frame
parser, link layer, dispatcher, store, executor, with control ticks in between) and traps on a
malformed reply or motors driven outside a run; `table` feeds arbitrary bytes to the table loader
and executor. Each target starts from the seeds make generates from protocol/vectors, in a corpus
directory of its own (a temporary one unless --corpus is given), so runs do not disturb the build
tree's corpus. Prints per target: executions, executions per second, coverage and features as
libFuzzer counts them, corpus size, and findings (crashes, leaks, timeouts, sanitizer reports;
their inputs are kept under --artifacts). Goal: >= 1,000,000 executions and 0 findings.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "firmware"
FUZZ_BUILD = FIRMWARE / "build" / "fuzz"
GOAL_EXECUTIONS = 1_000_000


@dataclass(frozen=True)
class FuzzResult:
    """What one libFuzzer run reported."""

    target: str
    seconds: int
    executions: int
    exec_per_s: int
    coverage: int
    features: int
    corpus: int
    findings: int


# Build the fuzz targets and their seeds with the firmware's Makefile (no-op when up to date).
def build(targets: list[str]) -> None:
    goals = [f"build/fuzz/fuzz_{t}" for t in targets] + ["build/fuzz/seeds.stamp"]
    result = subprocess.run(
        ["make", "-s", "-C", str(FIRMWARE), *goals], capture_output=True, text=True, check=False
    )
    if result.returncode != 0:
        sys.exit(f"fuzz_bench: make failed:\n{result.stderr.strip()}")


# Run one target for `seconds`; findings are counted from the artifacts libFuzzer leaves.
def run(target: str, seconds: int, corpus: Path, artifacts: Path) -> FuzzResult:
    corpus.mkdir(parents=True, exist_ok=True)
    artifacts.mkdir(parents=True, exist_ok=True)
    seeds = FUZZ_BUILD / f"seeds_{target}"
    if seeds.is_dir():
        for f in seeds.iterdir():
            shutil.copy(f, corpus / f.name)
    prefix = artifacts / f"{target}-"
    cmd = [
        str(FUZZ_BUILD / f"fuzz_{target}"),
        str(corpus),
        f"-max_total_time={seconds}",
        "-print_final_stats=1",
        "-max_len=1024",
        f"-artifact_prefix={prefix}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, errors="replace", check=False)
    log = proc.stdout + proc.stderr
    found = list(artifacts.glob(f"{target}-*"))
    if proc.returncode != 0 and not found:
        (artifacts / f"{target}-exit-{proc.returncode}.log").write_text(log)
        found = [None]

    def stat(name: str) -> int:
        m = re.search(rf"stat::{name}:\s*(\d+)", log)
        return int(m.group(1)) if m else 0

    last = re.findall(r"cov: (\d+) ft: (\d+) corp: (\d+)", log)
    cov, ft, corp = (int(x) for x in last[-1]) if last else (0, 0, 0)
    return FuzzResult(
        target,
        seconds,
        stat("number_of_executed_units"),
        stat("average_exec_per_sec"),
        cov,
        ft,
        corp,
        len(found),
    )


# Run every target and print its figures.
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=int, default=120, help="per target")
    p.add_argument("--targets", nargs="+", default=["frames", "table"])
    p.add_argument("--corpus", type=Path, help="keep the corpora here (default: temporary)")
    p.add_argument(
        "--artifacts",
        type=Path,
        default=Path(__file__).resolve().parents[1] / "firmware" / "build" / "fuzz-findings",
        help="where inputs that crash are kept (default: firmware/build/fuzz-findings, ignored)",
    )
    args = p.parse_args(argv)
    if shutil.which("clang++-14") is None:
        print(
            "fuzz_bench: clang++-14 not found (apt-get install clang-14 libclang-rt-14-dev)",
            file=sys.stderr,
        )
        return 2
    build(args.targets)
    total_findings = 0
    with tempfile.TemporaryDirectory() as tmp:
        base = args.corpus or Path(tmp)
        print(f"libFuzzer with ASan + UBSan, {args.seconds} s per target, one process each:")
        for target in args.targets:
            r = run(target, args.seconds, base / target, args.artifacts)
            total_findings += r.findings
            goal = "goal met" if r.executions >= GOAL_EXECUTIONS else "below the 10^6 goal"
            print(
                f"  {r.target:7s} {r.executions:>11,} executions ({r.exec_per_s:,}/s, {goal}), "
                f"cov {r.coverage}, features {r.features}, corpus {r.corpus}, "
                f"findings {r.findings}"
            )
    if total_findings:
        print(f"findings kept in {args.artifacts}/", file=sys.stderr)
    return 1 if total_findings else 0


if __name__ == "__main__":
    sys.exit(main())
