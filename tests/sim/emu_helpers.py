"""Helpers for the emulator tests: open an emu:// port in fast simulated time, build tables."""

from __future__ import annotations

import zlib

import serial

from uktool.sim.urlhandler import register
from uktool.trajectory.format import SLOPE, Segment, Table, TableHeader, encode_table
from uktool.wire import generated as g
from uktool.wire.link import Link

register()
CHAR_US = 10e6 / 115200  # one 8N1 byte at 115200 baud
PERIOD_US = 10_000


# Open a fast (realtime=0) emulator with its own state file and any extra URL options.
def open_emu(state, **opts) -> serial.SerialBase:
    query = "&".join(["realtime=0", f"state={state}"] + [f"{k}={v}" for k, v in opts.items()])
    return serial.serial_for_url(f"emu://test?{query}")


# A Link on an open port after a HELLO, configured from INFO.
def session(port) -> tuple[Link, object]:
    link = Link(port)
    info = link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH))
    link.configure(window_bytes=info.rx_window_bytes, ack_delay_max_ms=info.ack_delay_max_ms)
    return link, info


# A table: both wheels ramp up at `slope_q16` (Q16 counts/tick per tick), hold, ramp down to 0.
def trapezoid(
    slope_q16: int = 6554,
    ramp: int = 50,
    hold: int = 100,
    cpr: int = 1440,
    period_us: int = PERIOD_US,
) -> bytes:
    a = slope_q16 << 16
    segs = (
        Segment(SLOPE, ramp, a),
        Segment(SLOPE, hold, 0),
        Segment(SLOPE, ramp, -a),
        Segment(SLOPE, 1, 0),
    )
    header = TableHeader(period_us, cpr, 33_000, 200_000, 2 * ramp + hold + 1, 0, 0)
    return encode_table(Table(header, segs, segs))


# CRC-32 the protocol uses to name a table (the table's own, over all but its last 4 bytes).
def table_crc(table: bytes) -> int:
    return zlib.crc32(table[:-4])


# The pipelined upload of a table; returns the replies.
def upload(link: Link, table: bytes, crc: int | None = None) -> list[object]:
    msgs = [g.UploadBegin(len(table), table_crc(table) if crc is None else crc)]
    msgs += [g.UploadData(table[i : i + 58]) for i in range(0, len(table), 58)]
    msgs.append(g.UploadCommit())
    return [p.reply for p in link.pipeline(msgs, timeout_s=30)]


# Pump the link until an EVENT with `code` arrives; returns every async message seen.
def until_event(link: Link, code: int, timeout_s: float = 30) -> list[object]:
    seen: list[object] = []

    def done() -> bool:
        new = [m for _, m in link.take_async()]
        seen.extend(new)
        return any(isinstance(m, g.Event) and m.code == code for m in new)

    link.pump(done, timeout_s)
    return seen
