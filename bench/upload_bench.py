"""Upload goodput on both emulated robots, as a share of the line-rate ceiling of each.

    .venv/bin/python bench/upload_bench.py [--repeat 5] [--size BYTES]

Both robots run paced to the wall clock (as a real robot is) and the host is the real uktool
stack (pyserial URL, codec, windowed link layer, Device.upload). The time measured is from the
first UPLOAD_BEGIN byte to the UPLOAD_COMMIT acknowledgement; goodput = table bytes / that time.
Ceilings: simavr paces 11 bit times per byte at 115200 baud (16e6 / 1496 = 10,695 B/s); the
Python emulator models 8N1 (11,520 B/s). Requirement: >= 85 % on the avr target.
On simavr the same uploads are also timed in simulated time, from the harness's log of every UART
byte: from UPLOAD_BEGIN's first byte handed to the MCU to the last byte of the COMMIT's answer.
That figure leaves out the host's latency before the first byte and after the last one, and does
not move with the load of the machine running the simulation, which the wall-clock one does.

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

AVR_CPU_HZ = 16e6  # the ATmega328P simavr runs
CEILING_B_PER_S = {"avr": AVR_CPU_HZ / 1496, "python": 115200 / 10}
REQUIREMENT = 0.85
UNO_MAX = 1024 - EE_DATA_ADDR - SPARE_TABLE_BYTES  # MAX_TABLE_BYTES of store.h on an Uno


# The largest figure-eight at 0.2 m/s an Uno holds (220 s, ~846 bytes in channel mode): a table
# as the compiler writes them, ~28 bits a segment.
def compiled_table() -> bytes:
    from dataclasses import replace

    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    m = load_mission(Path(__file__).resolve().parents[1] / "examples" / "figure-eight.yaml")
    speed = replace(m.speed, law="constant", speed_mps=0.2)
    mission = replace(m, speed=speed, duration_s=220.0, laps=None)
    return compile_profile(plan(mission), CompileOptions(capacity_bytes=UNO_MAX)).data


# Simulated seconds of each upload in a uk_sim --uart-log: from each UPLOAD_BEGIN's first byte
# to the last byte of the MCU's answer to that upload's UPLOAD_COMMIT.
def simulated_seconds(log: Path) -> list[float]:
    from uktool.sim import avr
    from uktool.wire.codec import decode_frame
    from uktool.wire.errors import CodecError
    from uktool.wire.generated import MsgType

    frames = []  # (first byte's cycle, last byte's cycle, to the MCU, type, seq)
    pending: dict[bool, list] = {True: [], False: []}
    for b in avr.read_uart_log(log):
        pending[b.to_mcu].append(b)
        if b.value == 0:
            f, pending[b.to_mcu] = pending[b.to_mcu], []
            try:
                frame = decode_frame(bytes(x.value for x in f))
                kind, seq = frame.type, frame.seq
            except CodecError:
                kind, seq = -1, -1
            frames.append((f[0].cycle, f[-1].cycle, b.to_mcu, kind, seq))
    out = []
    begin = None
    for i, (first, _, to_mcu, kind, seq) in enumerate(frames):
        if to_mcu and kind == MsgType.UPLOAD_BEGIN:
            begin = first
        elif to_mcu and kind == MsgType.UPLOAD_COMMIT and begin is not None:
            # its answer: the first frame from the MCU with the commit's seq (the data before it
            # are pipelined: their answers may still follow the commit on the wire)
            answer = next(f for f in frames[i + 1 :] if not f[2] and f[4] == seq)
            out.append((answer[1] - begin) / AVR_CPU_HZ)
            begin = None
    return out


# Time `repeat` uploads of `table` on `url`; returns the seconds of each.
def measure(url: str, table: bytes, repeat: int) -> list[float]:
    from uktool.device.session import Device
    from uktool.trajectory.standstill import table_of_size

    times = []
    with Device.open(url) as dev:
        for _ in range(repeat):
            dev.upload(table_of_size(42), force=True)  # park: make room for the big one
            result = dev.upload(table, force=True)
            assert not result.skipped and result.retransmits == 0, result
            times.append(result.seconds)
    return times


# Start each target and print its figures.
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--size", type=int, default=UNO_MAX, help="filler table size in bytes")
    args = parser.parse_args(argv)
    from uktool.sim import avr
    from uktool.trajectory.standstill import table_of_size

    compiled = compiled_table()
    tables = (
        (f"a compiled {len(compiled)}-byte table (a 220 s figure-eight at 0.2 m/s)", compiled),
        (
            f"a {args.size}-byte filler table (one-tick segments of 3 bits: the device's checks'"
            " worst case, ~3 segments a byte)",
            table_of_size(args.size),
        ),
    )
    for what, table in tables:
        report(what, table, args.repeat, avr)
    return 0


# Upload `table` on both targets and print the figures.
def report(what: str, table: bytes, repeat: int, avr) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        url = f"emu://bench?realtime=1&state={tmp}/emu.json&eeprom_ms=0"
        rows.append(("python", measure(url, table, repeat)))
        why = avr.tools_missing() or (None if avr.default_firmware() else "firmware not built")
        if why:
            print(f"avr target skipped: {why}", file=sys.stderr)
        else:
            avr.build()
            log = Path(tmp) / "uart.log"
            with avr.AvrRobot(
                avr.default_firmware(),
                eeprom_path=Path(tmp) / "ee.bin",
                realtime=True,
                uart_log_path=log,
            ) as robot:
                rows.append(("avr", measure(robot.url, table, repeat)))
            rows.append(("avr simulated", simulated_seconds(log)[1::2]))  # every other: the park
    print(f"upload of {what}, {repeat} runs per target (median):")
    for target, times in rows:
        t = statistics.median(times)
        goodput = len(table) / t
        share = goodput / CEILING_B_PER_S[target.split()[0]]
        verdict = ""
        if target.startswith("avr"):
            ok = share >= REQUIREMENT
            verdict = "  (requirement >= 85 %: " + ("met)" if ok else "NOT met)")
        print(
            f"  {target:13s} {1000 * t:7.1f} ms  {goodput:8.0f} B/s  {100 * share:5.1f} % of the "
            f"{CEILING_B_PER_S[target.split()[0]]:,.0f} B/s ceiling{verdict}"
        )


if __name__ == "__main__":
    sys.exit(main())
