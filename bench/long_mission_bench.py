"""Long and large missions (issue 13, item 7): how soon each is refused, and where time goes.

    10,000 waypoints        refused when loaded (the limit is 1,000)
    an hour's circle        planned (with progress on stderr), then compiled against an Uno's
                            Uno capacity: the fit stops as soon as the table is certain not to fit

Run: .venv/bin/python bench/long_mission_bench.py   (prints figures; no pass/fail; ~2 minutes)
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import yaml

from uktool import progress
from uktool.errors import InputError
from uktool.mission.load import load_mission
from uktool.planning.planner import plan
from uktool.sim.emulator import EE_DATA_ADDR
from uktool.trajectory.compiler import CompileOptions, compile_profile
from uktool.trajectory.standstill import SPARE_TABLE_BYTES

ROOT = Path(__file__).resolve().parents[1]
UNO_BYTES = 1024 - EE_DATA_ADDR - SPARE_TABLE_BYTES  # the largest table an Uno stores


# Seconds `fn` takes and what it returned or raised (first 160 characters).
def timed(fn) -> tuple[float, object]:
    start = time.perf_counter()
    try:
        out: object = fn()
    except InputError as exc:
        out = f"refused: {str(exc)[:160]}"
    return time.perf_counter() - start, out


def main() -> None:
    progress.install(progress.StderrProgress(sys.stderr))
    base = yaml.safe_load((ROOT / "examples" / "diff-circle.yaml").read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory() as tmp:
        many = dict(base, laps=1)
        pts = [
            [3 * math.cos(2 * math.pi * i / 1e4), 3 * math.sin(2 * math.pi * i / 1e4)]
            for i in range(10_000)
        ]
        many["path"] = {"kind": "waypoints", "closed": True, "points": pts}
        path = Path(tmp) / "many.yaml"
        path.write_text(yaml.safe_dump(many), encoding="utf-8")
        seconds, out = timed(lambda: load_mission(path))
        print(f"10,000 waypoints: {seconds:.2f} s to load; {out}")
        hour = {k: v for k, v in base.items() if k != "laps"}
        hour["duration"] = 3600
        path = Path(tmp) / "hour.yaml"
        path.write_text(yaml.safe_dump(hour), encoding="utf-8")
        m = load_mission(path)
        seconds, profile = timed(lambda: plan(m))
        print(f"3600 s circle: planned in {seconds:.1f} s")
        options = CompileOptions(capacity_bytes=UNO_BYTES, source=path.name)
        seconds, out = timed(lambda: compile_profile(profile, options))
        print(f"3600 s circle: compiled against {UNO_BYTES} bytes in {seconds:.1f} s; {out}")


if __name__ == "__main__":
    main()
