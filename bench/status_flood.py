"""A run under a flood of STATUS requests: the control tick, telemetry and events it leaves.

    .venv/bin/python bench/status_flood.py [--target avr|python] [--requests 9800] [--ticks 400]

Uploads a constant-rate table of `--ticks` ticks, starts it and, from the first TELEMETRY on,
writes `--requests` STATUS_GET frames back to back, each repeating the seq of the RUN (a
read-only duplicate, which the device answers every time: the most reply traffic one host can
cause). On the line that is ~7 bytes per request at 115200 baud, so 9,800 requests keep the
device's receive line saturated for the whole run. Prints what came back: TELEMETRY frames
against the run's ticks, frames flagged TX_DROPPED, the final TELEMETRY, the tick stamped on
EVENT TABLE_DONE and STOPPED, and on simavr (`--target avr`) the control tick's span and own
cycles and the tick period from the scope pin.

Requirements (reliability item 10): tick <= 2,000 cycles and period within +-1 % of 10 ms under
the flood; no TELEMETRY lost, any loss flagged in the next frame; the final TELEMETRY and
TABLE_DONE always sent; events stamped with the tick they happened in.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REQUIREMENT_TICK_CYCLES = 2000
REQUIREMENT_PERIOD_TOLERANCE = 0.01
PERIOD_CYCLES = 160_000  # 10 ms at 16 MHz


@dataclass
class FloodResult:
    """What the host received during a run under a STATUS flood."""

    table_ticks: int
    requests: int
    frame: bytes  # the STATUS_GET frame repeated
    status_replies: int = 0
    telemetry: list[Any] = field(default_factory=list)
    events: list[Any] = field(default_factory=list)

    # The EVENT of `code` (the first one), or None.
    def event(self, code: int) -> Any:
        return next((e for e in self.events if e.code == code), None)

    # TELEMETRY frames flagged TX_DROPPED.
    def flagged(self) -> int:
        from uktool.wire import generated as g

        return sum(1 for t in self.telemetry if t.flags & g.TelemetryFlag.TX_DROPPED)

    # Run ticks up to the last one (EVENT STOPPED's) with no TELEMETRY (telemetry_divider 1:
    # every tick of the run reports).
    def missing_ticks(self) -> list[int]:
        from uktool.wire import generated as g

        seen = {t.tick for t in self.telemetry}
        stopped = self.event(g.EventCode.STOPPED)
        last = stopped.tick if stopped is not None else max(seen, default=0)
        return [k for k in range(1, last + 1) if k not in seen]

    # Missing ticks that the next TELEMETRY after them does not flag TX_DROPPED.
    def unflagged_gaps(self) -> list[int]:
        from uktool.wire import generated as g

        ticks = sorted(self.telemetry, key=lambda t: t.tick)
        return [
            b.tick
            for a, b in itertools.pairwise(ticks)
            if b.tick > a.tick + 1 and not b.flags & g.TelemetryFlag.TX_DROPPED
        ]


# `requests` STATUS_GET frames with the seq `seq` (the RUN's: every copy is a read-only duplicate).
def flood_wire(requests: int, seq: int = 0) -> bytes:
    from uktool.wire import generated as g
    from uktool.wire.codec import encode

    return encode(g.StatusGet(), seq) * requests


# Upload and start the table, flood STATUS_GET from the first TELEMETRY on and collect every
# frame until EVENT STOPPED (or a fault). `dev` is an open uktool.device.session.Device.
def flood_run(dev: Any, ticks: int, requests: int, timeout_s: float = 120.0) -> FloodResult:
    from uktool.trajectory.standstill import constant_rate_table
    from uktool.wire import generated as g
    from uktool.wire.codec import decode_payload

    dev.request(g.ParamDefaults())
    dev.upload(constant_rate_table(ticks))
    dev.run()
    flood = flood_wire(requests, (dev.link._next_seq - 1) & 0xFF)
    result = FloodResult(ticks, requests, flood[: len(flood) // requests])
    deframer = dev.link.deframer  # it may hold the start of a frame already
    for seq, msg in dev.link.take_async():  # what the link already read after the RUN's ACK
        (result.telemetry if isinstance(msg, g.Telemetry) else result.events).append(msg)
        del seq
    writer: threading.Thread | None = None
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if writer is None and result.telemetry:
            writer = threading.Thread(target=dev.stream.write, args=(flood,), daemon=True)
            writer.start()
        for frame in deframer.feed(dev.stream.read(4096)):
            msg = decode_payload(frame)
            if isinstance(msg, g.Telemetry):
                result.telemetry.append(msg)
            elif isinstance(msg, g.Event):
                result.events.append(msg)
            elif isinstance(msg, g.Status):
                result.status_replies += 1
        if any(e.code in (g.EventCode.STOPPED, g.EventCode.FAULT_RAISED) for e in result.events):
            break
    if writer is not None:
        writer.join(timeout=timeout_s)
    return result


@dataclass(frozen=True)
class TickFigures:
    """The control tick on simavr while the flood was on the line and the run went on."""

    ticks: int
    span_max_cycles: int  # scope pin high, interrupt handlers included
    own_max_cycles: int  # without the interrupt handlers that ran inside
    period_min_cycles: int
    period_max_cycles: int
    flood_bytes: int  # flood bytes the MCU received in the window
    window_s: float


# Control-tick figures of a simavr tick log between two cycles.
def tick_figures(
    tick_log: Path, first_cycle: int, last_cycle: int, flood_bytes: int
) -> TickFigures:
    rows = [tuple(int(v) for v in line.split()) for line in tick_log.read_text().splitlines()]
    rows = [r for r in rows if first_cycle <= r[0] <= last_cycle]
    periods = [b[0] - a[0] for a, b in itertools.pairwise(rows)]
    return TickFigures(
        len(rows),
        max(r[1] for r in rows),
        max(r[2] for r in rows),
        min(periods),
        max(periods),
        flood_bytes,
        (last_cycle - first_cycle) / 16e6,
    )


# The flood on the Python emulator (its state file in `tmp`).
def measure_python(tmp: Path, ticks: int, requests: int) -> FloodResult:
    from uktool.device.session import Device

    with Device.open(f"emu://flood?state={tmp}/emu.json&eeprom_ms=3.3") as dev:
        return flood_run(dev, ticks, requests)


# The flood on firmware `elf` on simavr, with the control tick's figures from the scope pin.
def measure_avr(elf: Path, tmp: Path, ticks: int, requests: int) -> tuple[FloodResult, TickFigures]:
    from uktool.device.session import Device
    from uktool.sim import avr

    avr.build()
    tick_log = tmp / "ticks.txt"
    robot = avr.AvrRobot(
        elf,
        eeprom_path=tmp / "eeprom.bin",
        uart_log_path=tmp / "uart.log",
        extra_args=("--tick-log", str(tick_log)),
    )
    with robot:
        with Device.open(robot.url) as dev:
            res = flood_run(dev, ticks, requests)
        robot.stop()
    log = avr.read_uart_log(tmp / "uart.log")
    to_mcu = [b for b in log if b.to_mcu]
    at = bytes(b.value for b in to_mcu).find(res.frame * 2)
    if at < 0:
        raise RuntimeError("the flood never reached the MCU")
    # the ticks while the flood was on the line and the run went on
    first = to_mcu[at].cycle
    last = min(to_mcu[-1].cycle, max(b.cycle for b in log if not b.to_mcu))
    return res, tick_figures(tick_log, first, last, len(to_mcu) - at)


# The printable lines of a result.
def summary(res: FloodResult) -> list[str]:
    from uktool.wire import generated as g

    done = res.event(g.EventCode.TABLE_DONE)
    stopped = res.event(g.EventCode.STOPPED)
    last = max(res.telemetry, key=lambda t: t.tick) if res.telemetry else None
    final = "none" if last is None else f"tick {last.tick}, state {g.State(last.state).name}"
    return [
        f"flood:           {res.requests} STATUS_GET, {res.status_replies} STATUS replies",
        f"telemetry:       {len(res.telemetry)} frames, {len(res.missing_ticks())} run ticks "
        f"without one, {res.flagged()} flagged TX_DROPPED, "
        f"{len(res.unflagged_gaps())} gaps not flagged",
        f"final telemetry: {final}"
        + ("" if stopped is None else f" (EVENT STOPPED at tick {stopped.tick})"),
        "TABLE_DONE:      "
        + ("missing" if done is None else f"tick {done.tick}, detail {done.detail}")
        + f" (table of {res.table_ticks} ticks)",
    ]


# Parse the command line.
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", choices=("avr", "python"), default="avr")
    parser.add_argument("--requests", type=int, default=9800)
    parser.add_argument("--ticks", type=int, default=400, help="table length in ticks")
    parser.add_argument("--elf", type=Path, default=None, help="firmware ELF (avr target)")
    return parser.parse_args(argv)


# The printable lines of the tick figures, with their verdicts.
def tick_summary(t: TickFigures) -> list[str]:
    tol = REQUIREMENT_PERIOD_TOLERANCE * PERIOD_CYCLES
    ok_period = (
        PERIOD_CYCLES - tol <= t.period_min_cycles and t.period_max_cycles <= PERIOD_CYCLES + tol
    )
    ok_span = t.span_max_cycles <= REQUIREMENT_TICK_CYCLES
    return [
        f"flood on line:   {t.flood_bytes} bytes to the MCU over {t.window_s:.2f} s simulated, "
        f"{t.ticks} ticks",
        f"tick cycles:     span max {t.span_max_cycles}, own max {t.own_max_cycles} "
        f"({'within' if ok_span else 'OVER'} the {REQUIREMENT_TICK_CYCLES}-cycle budget)",
        f"tick period:     {t.period_min_cycles / 16e3:.3f} .. {t.period_max_cycles / 16e3:.3f} ms "
        f"({'within' if ok_period else 'OUTSIDE'} 10 ms +-1 %)",
    ]


# Run the bench on the chosen target.
def main(argv: list[str] | None = None) -> int:
    from uktool.sim import avr

    args = parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.target == "python":
            res = measure_python(Path(tmp), args.ticks, args.requests)
            print("target:          python emulator")
            print("\n".join(summary(res)))
            return 0
        why = avr.tools_missing()
        elf = args.elf or avr.default_firmware()
        if why or elf is None:
            print(
                f"status_flood: {why or 'no firmware ELF (make -C firmware uno)'}", file=sys.stderr
            )
            return 1
        res, ticks = measure_avr(elf, Path(tmp), args.ticks, args.requests)
    print(f"target:          simavr, {elf}")
    print("\n".join(summary(res) + tick_summary(ticks)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
