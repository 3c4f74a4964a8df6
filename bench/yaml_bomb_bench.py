"""Hostile YAML against `uktool plan` (issue 13, item 6): wall time, stderr bytes and peak memory
of the whole command (a fresh process, Python start-up included) for each attack file.

Run: .venv/bin/python bench/yaml_bomb_bench.py   (prints figures; no pass/fail)
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "corpus" / "missions"
ATTACKS = ("alias_bomb.yaml", "unknown_field_long_value.yaml", "recursive_alias.yaml")


# Files made here: the largest value under the expansion bound, and a 1 MB file of aliases.
def generated(directory: Path) -> list[Path]:
    base = (ROOT / "examples" / "diff-circle.yaml").read_text(encoding="utf-8")
    under = ["  b0: &b0 [" + ", ".join(["lol"] * 9) + "]"]
    for i in range(1, 5):
        under.append(f"  b{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * 9) + "]")
    near = directory / "near_the_bound.yaml"  # 66,430 values in an unknown field
    near.write_text(base.replace("path:\n", "notes:\n" + "\n".join(under) + "\npath:\n", 1))
    wide = directory / "one_megabyte_of_aliases.yaml"
    refs = ", ".join(["*w"] * 190_000)  # 950 kB: every alias names a 9-string list
    wide.write_text(
        base.replace("path:\n", f"w: &w [1, 2, 3, 4, 5, 6, 7, 8, 9]\nnotes: [{refs}]\npath:\n", 1)
    )
    return [near, wide]


# Run `uktool plan path`: (seconds, exit status, stderr bytes, peak RSS of the child in MB).
def measure(path: Path) -> tuple[float, int, int, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", "plan", path.name],
        cwd=path.parent,
        capture_output=True,
        timeout=600,
        check=False,
    )
    seconds = time.perf_counter() - start
    rss = max(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, before) / 1024
    return seconds, proc.returncode, len(proc.stderr), rss


def main() -> None:
    startup = subprocess.run([sys.executable, "-m", "uktool", "--help"], capture_output=True)
    assert startup.returncode == 0
    with tempfile.TemporaryDirectory() as tmp:
        files = [CORPUS / name for name in ATTACKS] + generated(Path(tmp))
        print(f"{'file':<34} {'size':>9} {'time':>7} {'rc':>3} {'stderr':>8} {'peak RSS':>9}")
        for path in files:
            seconds, rc, err, rss = measure(path)
            size = path.stat().st_size
            print(f"{path.name:<34} {size:7d} B {seconds:5.2f} s {rc:3d} {err:6d} B {rss:6.0f} MB")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "uktool", "--help"], capture_output=True, check=True)
    print(f"(`uktool --help` alone, for Python start-up: {time.perf_counter() - t0:.2f} s)")


if __name__ == "__main__":
    main()
