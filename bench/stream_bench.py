"""A 30-minute figure-eight streamed to both emulated robots (`uktool run --stream`), as fast as
they run.

    .venv/bin/python bench/stream_bench.py [--minutes 30] [--target python|avr|both]
                                           [--window COUNTS] [--host-queue BYTES]

The table: examples/figure-eight.yaml as one mission of `--minutes` with two laps each 40 s, from
rest to rest (30 min: 90 laps, 8,927 bytes in channel mode: 10 times what an Uno's table slot
holds). The host is the
real uktool stack (Device, the link layer, run_table with the stream feeder). The Python twin
runs with realtime=0 (as fast as the host digests its telemetry), the firmware on simavr as fast
as simavr runs it. Printed per target: the robot time and the wall time, the table bytes, the
device queue's fewest bytes (EVENT STREAM_DONE), underruns (must be 0), chunks taken and refused,
goodput (table bytes per wire byte of the stream's frames, refused ones included) and the stream's
mean rate; and whether the last tick's reference positions are the reference executor's.
`--window` compiles the lap with that travel window (0.05: a denser table, ~30 B/s);
`--host-queue` makes the host count the device's queue that size (160: twice the real one), and
the figures add the queue size the refusals showed.

Measured, 30 minutes, the 8,927-byte table (5.0 B/s), the twin alone at a load of ~2: 36.2 s
(50x real time), the queue's lowest 35 of 80 bytes, 0 underruns, 0 chunks refused (265 taken),
goodput 77.0 %, the last tick the reference executor's; simavr (the same load) 538.2 s (3.3x
real time), the queue's lowest 40, 0 underruns, 0 refused (269 taken), goodput 76.8 %, the last
tick the reference executor's. Before channel mode (one 40 s lap's wheel
segments repeated 45 times, a 15,294-byte table, 8.5 B/s; a shared 2-core machine, four jobs at
once): the twin 70.7 s (25x real time), simavr 725 s (2.5x); both: the queue's lowest 33 of
80 bytes, 0 underruns, 0 chunks refused (451 taken), goodput 77.2 % (table bytes per wire byte of
STREAM_BEGIN and STREAM_DATA), 180,005 telemetry rows, the last tick the reference executor's.

`--minutes 2 --window 0.05 --host-queue 160` (a 3,572-byte table, 29.8 B/s; a host that counts
the queue twice its size), same machine: 2 chunks refused (while the queue fills: 54 bytes, then
27, which shows the queue to hold at most 80), 0 underruns, the queue's lowest 20 (twin) and 35
(simavr) of 80 bytes, goodput 77.9 % and 74.9 %. The feeder that only halved a refused chunk had
every other one refused: the twin underran after 45 s (30 refused of 70), simavr completed with
1,308 refused of 2,456 and a goodput of 10.1 %.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

LAP_S = 40.0


# The long table: the figure-eight planned as one mission of `minutes` (two loops each LAP_S,
# starting and ending at rest), and how many LAP_S it lasts.
def tables(minutes: float, window: float | None = None) -> tuple[bytes, int]:
    import yaml

    from uktool.mission.load import parse_mission
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    root = Path(__file__).resolve().parents[1]
    data = yaml.safe_load((root / "examples" / "figure-eight.yaml").read_text())
    n = max(1, round(minutes * 60 / LAP_S))
    data["duration"] = LAP_S * n
    data["laps"] = 2 * n
    m = parse_mission(data, "figure-eight.yaml")
    options = CompileOptions(period_us=10_000)
    if window is not None:
        options = replace(options, travel_window_counts=window)
    return compile_profile(plan(m), options).data, n


# Stream `table` to `url`; the figures of the run.
def measure(url: str, table: bytes) -> dict:
    from uktool.device.run import RunHeader, run_table
    from uktool.device.session import Device
    from uktool.trajectory.executor import TableExecutor
    from uktool.trajectory.format import decode_table

    decoded = decode_table(table)
    total = decoded.header.total_ticks
    last: dict = {}

    def on_row(row: dict) -> None:
        if row["tick"] == total:
            last.update(row)

    with Device.open(url) as dev:
        header = RunHeader(10_000, dev.param_get("counts_per_rev"), 0.0, 0.0, 0)
        start = time.monotonic()
        result = run_table(dev, header, None, on_row=on_row, stream=table)
        wall = time.monotonic() - start
    ex = TableExecutor(decoded)
    for _ in range(total):
        ex.step()
    exact = bool(last) and all(
        last[f"{side}_ref_counts"] == ex.wheel_q32(w)[0] >> 32
        for w, side in enumerate(("left", "right"))
    )
    s = result.stream
    assert s is not None
    return {
        "outcome": result.outcome,
        "robot_s": total / 100,
        "wall_s": wall,
        "bytes": len(table),
        "lowest": s.lowest_fill,
        "underruns": int(s.underrun),
        "taken": s.chunks_taken,
        "refused": s.chunks_refused,
        "goodput": s.goodput,
        "rows": result.rows,
        "exact": exact,
        "bound": s.queue_bound,
    }


# Print one target's figures.
def report(target: str, r: dict) -> None:
    print(
        f"  {target:6s} {r['outcome']}: {r['robot_s'] / 60:.1f} min of robot time in "
        f"{r['wall_s']:.1f} s ({r['robot_s'] / r['wall_s']:.1f}x real time), {r['bytes']:,} "
        f"bytes ({r['bytes'] / r['robot_s']:.1f} B/s), queue lowest {r['lowest']} of 80 bytes, "
        f"underruns {r['underruns']}, chunks {r['taken']} taken / {r['refused']} refused, "
        f"goodput {100 * r['goodput']:.1f} %, {r['rows']:,} telemetry rows, last tick "
        + ("= reference executor" if r["exact"] else "DIFFERS from the reference executor")
        + (f", the queue at most {r['bound']} bytes by the refusals" if r["bound"] else "")
    )


# Build the table and stream it to each target.
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--target", choices=("python", "avr", "both"), default="both")
    parser.add_argument("--window", type=float, default=None, help="travel window, counts")
    parser.add_argument("--host-queue", type=int, default=None, help="the queue the host counts")
    args = parser.parse_args(argv)
    from uktool.device import stream
    from uktool.sim import avr

    if args.host_queue is not None:
        stream.QUEUE_BYTES = args.host_queue
    table, n = tables(args.minutes, args.window)
    print(f"figure-eight, {n} x {LAP_S:.0f} s ({2 * n} laps): a {len(table):,}-byte table")
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        if args.target in ("python", "both"):
            r = measure(f"emu://bench?realtime=0&state={tmp}/emu.json", table)
            report("python", r)
            ok &= r["underruns"] == 0 and r["exact"]
        if args.target in ("avr", "both"):
            why = avr.tools_missing() or (None if avr.default_firmware() else "no firmware")
            if why:
                print(f"  avr target skipped: {why}", file=sys.stderr)
            else:
                avr.build()
                with avr.AvrRobot(avr.default_firmware(), eeprom_path=Path(tmp) / "ee.bin") as bot:
                    r = measure(bot.url, table)
                report("avr", r)
                ok &= r["underruns"] == 0 and r["exact"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
