"""Upload goodput on both emulated robots, as a share of the line-rate ceiling of each.

    .venv/bin/python bench/upload_bench.py [--repeat 5] [--size BYTES]

Both robots run paced to the wall clock (as a real robot is) and the host is the real uktool
stack (pyserial URL, codec, windowed link layer, Device.upload). The time measured is from the
first UPLOAD_BEGIN byte to the UPLOAD_COMMIT acknowledgement; goodput = table bytes / that time.
Ceilings: simavr paces 11 bit times per byte at 115200 baud (16e6 / 1496 = 10,695 B/s); the
Python emulator models 8N1 (11,520 B/s). Requirement: >= 85 % on the avr target.

The Uno's data region is 904 bytes shared by the stored table and the one being uploaded, and
the device keeps room for the smallest table (42 bytes), so the largest table an Uno takes is
854 bytes (886 before the parameters had two slots), and a 1 KB table cannot be measured there;
that size is the default here.
Between measured uploads a 42-byte table is uploaded so that the large one always fits beside
the stored one.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from uktool.sim.emulator import EE_DATA_ADDR
from uktool.trajectory.standstill import SPARE_TABLE_BYTES

CEILING_B_PER_S = {"avr": 16e6 / 1496, "python": 115200 / 10}
REQUIREMENT = 0.85
UNO_MAX = 1024 - EE_DATA_ADDR - SPARE_TABLE_BYTES  # MAX_TABLE_BYTES of store.h on an Uno


# Time `repeat` uploads of a `size`-byte table on `url`; returns the seconds of each.
def measure(url: str, size: int, repeat: int) -> list[float]:
    from uktool.device.session import Device
    from uktool.trajectory.standstill import table_of_size

    times = []
    with Device.open(url) as dev:
        for _ in range(repeat):
            dev.upload(table_of_size(42), force=True)  # park: make room for the big one
            big = bytearray(table_of_size(size))
            result = dev.upload(bytes(big), force=True)
            assert not result.skipped and result.retransmits == 0, result
            times.append(result.seconds)
    return times


# Start each target and print its figures.
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--size", type=int, default=UNO_MAX, help="table size in bytes")
    args = parser.parse_args(argv)
    from uktool.sim import avr

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        url = f"emu://bench?realtime=1&state={tmp}/emu.json&eeprom_ms=0"
        rows.append(("python", measure(url, args.size, args.repeat)))
        why = avr.tools_missing() or (None if avr.default_firmware() else "firmware not built")
        if why:
            print(f"avr target skipped: {why}", file=sys.stderr)
        else:
            avr.build()
            with avr.AvrRobot(
                avr.default_firmware(), eeprom_path=Path(tmp) / "ee.bin", realtime=True
            ) as robot:
                rows.append(("avr", measure(robot.url, args.size, args.repeat)))
    note = " (the largest an Uno stores: a 1 KB table does not fit)" if args.size == UNO_MAX else ""
    print(f"upload of a {args.size}-byte table{note}, {args.repeat} runs per target (median):")
    ok = True
    for target, times in rows:
        t = statistics.median(times)
        goodput = args.size / t
        share = goodput / CEILING_B_PER_S[target]
        verdict = ""
        if target == "avr":
            ok = share >= REQUIREMENT
            verdict = "  (requirement >= 85 %: " + ("met)" if ok else "NOT met)")
        print(
            f"  {target:6s} {1000 * t:7.1f} ms  {goodput:8.0f} B/s  "
            f"{100 * share:5.1f} % of the {CEILING_B_PER_S[target]:,.0f} B/s ceiling{verdict}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
