"""The Python simulated device: the firmware's behaviour (protocol/spec.md) in simulated time.

`SimDevice` is a pure simulation with a clock in microseconds that only moves when its owner
calls `run_until(t_us)`. Bytes from the host go onto a 115200-baud line (`host_write`), arrive one
character time apart, pass a receive ring of the board's size (bytes lost when it is full are
counted, as the real ring would), are deframed and dispatched in order. Replies and async messages
go out on the other line through a TX buffer of the board's size; `host_read` returns what has
reached the host. Control ticks run at the board's period and drive the plant (drive.py).

Storage timing follows the firmware's EEPROM writer: each byte written costs `eeprom_ms`
(3.3 ms on an ATmega, the default), and a request that writes EEPROM is answered when its bytes
are stored, so a slow EEPROM slows the host's window down exactly as on the robot. While a request
waits, the bytes behind it stay in the ring, watched for an ESTOP frame only, which acts at once
(firmware Device::watch_rx).
"""

from __future__ import annotations

import itertools
import math
import random
import struct
import zlib
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uktool import __version__
from uktool.sim import plant as pm
from uktool.sim import state as st
from uktool.sim.body import make_body
from uktool.sim.controller import Gains, as_i32
from uktool.sim.drive import DRIVING, RUNNING, STOPPING, DriveSetpoints, Run, duty_of
from uktool.sim.options import EmuOptions
from uktool.sim.responder import BadLength, Responder
from uktool.sim.stream import StreamQueue, begin_refusal
from uktool.sim.uart import Line
from uktool.trajectory.format import MIN_TABLE_BYTES, TableError, decode_device_table
from uktool.trajectory.standstill import SPARE_TABLE_BYTES
from uktool.wire import codec
from uktool.wire import generated as g
from uktool.wire.crc import crc16

E, S = g.ErrorCode, g.State
MOVING = (S.RUNNING, S.STOPPING, S.DRIVING)  # the states whose ticks run the controllers
PHASES = {S.RUNNING: RUNNING, S.STOPPING: STOPPING, S.DRIVING: DRIVING}
SWAP_MOTORS, SWAP_ENCODERS = 16, 32  # polarity bits 4 and 5
# Largest |left|, |right| of a DRIVE per mode (firmware Device::on_drive).
DRIVE_LIMITS = {g.DriveMode.RATE: g.DRIVE_RATE_MAX_Q16, g.DriveMode.PWM: g.PWM_FULL_SCALE}
PARAMS = {p[0]: p for p in g.PARAMS}  # id -> (id, name, type, unit, min, max, default, format)
PARAM_ID = {p[1]: p[0] for p in g.PARAMS}
PARAM_RANGES = {p[1]: (p[4], p[5]) for p in g.PARAMS}
# firmware/src/core/store.h: two parameter slots and two table slot records come first
EE_PARAMS_SLOT_BYTES = 56
PARAMS_VERSION = 3  # firmware store.cpp: 18 parameters since the driver and baud
EE_DATA_ADDR = 2 * EE_PARAMS_SLOT_BYTES + 2 * 12
EE_RECORD_BYTES = 12
EVENT_QUEUE = 4  # firmware Device::events_: EVENTs beyond four waiting ones are dropped
ACK_DELAY_MAX_MS = 300  # firmware device_link.cpp, for 3.3 ms EEPROM bytes; scaled with eeprom_ms
UPLOAD_TYPES = range(g.UploadBegin.TYPE, g.UploadAbort.TYPE + 1)  # frames that keep an upload alive
UPLOAD_IDLE_US = g.UPLOAD_IDLE_TIMEOUT_MS * 1000.0
TELEMETRY_WIRE_BYTES = codec.BY_NAME["TELEMETRY"].max_len + 6  # COBS, delimiter, seq, type, CRC
EVENT_WIRE_BYTES = codec.BY_NAME["EVENT"].max_len + 6


@dataclass(frozen=True)
class BoardSpec:
    """What a board offers the protocol: EEPROM, receive ring, TX buffer, control period."""

    name: str
    eeprom_bytes: int
    rx_window_bytes: int = 192  # INFO.rx_window_bytes (firmware app.cpp UK_RX_WINDOW_BYTES)
    rx_ring_bytes: int = 191  # a 192-byte ring holds 191 (hal/avr/serial.cpp UK_SERIAL_RX_BYTES)
    tx_ring_bytes: int = 127  # 128-byte TX ring, 127 usable (UK_SERIAL_TX_BYTES)
    control_period_us: int = 10_000


BOARD_SPECS = {
    "uno": BoardSpec("uno", 1024),
    "nano": BoardSpec("nano", 1024),
    "mega": BoardSpec("mega", 4096),
}


class SimDevice:
    """A robot in simulated time: wire, ring, link layer, state machine, run and plant."""

    def __init__(self, opts: EmuOptions, state_path: Path | None) -> None:
        self.opts = opts
        self.board = BOARD_SPECS[opts.board]
        self.state_path = state_path
        rng = random.Random(opts.seed)
        self.to_device = Line(opts.baud, opts.noise, rng)
        self.to_host = Line(opts.baud, opts.noise, rng)
        self.eeprom_us = opts.eeprom_ms * 1000.0
        self.now_us = 0.0
        self.body = make_body(opts)  # the ideal plant, or the world's physics
        self.duty = (0.0, 0.0)
        self.boot()

    # ---- boot and storage ---------------------------------------------------------------------

    # Power-up or reset: read the EEPROM (state file), motors off, no session, EVENT BOOT. After a
    # reset (`reset=True`) the line runs at the stored `baud` parameter, as the firmware's UART
    # does (the defaults' 115200 when none are stored); at power-up it runs at the `baud` option.
    def boot(self, reset: bool = False) -> None:
        loaded = st.load_state(self.state_path, PARAM_RANGES)
        self.stored = loaded.state.table
        self.fault_bits = 0
        if self.stored is not None and not self._table_ok(self.stored):
            self.stored, self.fault_bits = None, g.Fault.TABLE_CORRUPT
        if loaded.table_corrupt:
            self.fault_bits |= g.Fault.TABLE_CORRUPT
        self.params = {p[1]: p[6] for p in g.PARAMS}
        self.params_saved: dict[str, int] | None = None  # the parameters the EEPROM holds
        if not loaded.params_corrupt and not loaded.state.params:
            pass  # blank EEPROM (a new board): the defaults, nothing to report (store.cpp)
        elif loaded.params_corrupt or set(loaded.state.params) != set(self.params):
            self.fault_bits |= g.Fault.PARAMS_CORRUPT  # damaged: defaults
        else:
            self.params.update(loaded.state.params)
            self.params_saved = dict(self.params)
        # The two parameter slots (store.h): the current block in slot 0, the other unknown.
        self.param_slots: list[bytes | None] = [
            _params_block(self.params_saved, 0) if self.params_saved else None,
            None,
        ]
        self.param_slot, self.param_seq = (0 if self.params_saved else 1), 0
        if reset:
            self.to_device.set_baud(self.params["baud"])
            self.to_host.set_baud(self.params["baud"])
        self.state = S.READY if self.stored else S.IDLE
        # An ESTOP latched before the reset or power cycle (firmware Store::latch_boot): FAULT.
        self.estop_latched = loaded.state.estop_latched
        if self.estop_latched:
            self.fault_bits |= g.Fault.ESTOP
            self.state = S.FAULT
        self.boot_us = self.now_us
        self.next_tick_us = self.now_us + self.board.control_period_us
        self.responder = Responder(self._handle, length_after_state=True)
        self.ring: deque[int] = deque()
        self.watch = codec.Deframer()  # the ESTOP watch over ring bytes behind a waiting request
        self.watched = 0  # ring bytes the watch has read
        self.rx_overflow = 0
        self.busy_until = self.now_us  # the main loop waits on a request until then
        # (code, detail, run tick it happened in) waiting for TX room
        self.events: deque[tuple[int, int, int]] = deque()
        self.replies: deque[tuple[float, bytes]] = deque()
        self.last_reply_us = self.now_us
        self.ee_free_us = self.now_us
        self._reply_at = self.now_us
        self._later: list[tuple[int, int]] = []  # events to send after the current reply
        self.staging: bytearray | None = None
        self.upload_total = self.upload_crc = 0
        self.upload_heard_us = self.now_us  # the last upload frame (firmware upload_heard_ms_)
        self.run: Run | None = None
        self.stream: StreamQueue | None = None  # a streamed run's table (STREAM_BEGIN)
        self.run_tick = 0
        self.tx_dropped = False
        self.last_rx_us = self.now_us
        self.counts_prev = self._counts()
        self._set_duty((0, 0))
        self._queue_event(g.EventCode.BOOT, 1)  # detail: MCUSR with PORF, a power-on reset
        self._flush_events()

    # At boot the firmware checks a stored table's format and CRC-32 (store.cpp Store::boot).
    def _table_ok(self, table: bytes) -> bool:
        try:
            decode_device_table(table, "stored table")
        except TableError:
            return False
        return True

    # The commit checks of firmware Store::finish_verify on a complete staged table.
    def _table_error(self, data: bytes) -> int:
        if len(data) < MIN_TABLE_BYTES:
            return E.TABLE_INVALID
        try:
            table = decode_device_table(data, "staged table")
        except TableError:
            return E.TABLE_INVALID
        if table.header.counts_per_rev != self.params["counts_per_rev"]:
            return E.TABLE_INVALID
        if table.header.period_us != self.board.control_period_us:
            return E.PERIOD_MISMATCH
        return E.OK

    # Write the EEPROM image (table and parameters) to the state file.
    def _persist(self) -> None:
        saved = st.StoredState(self.stored, dict(self.params_saved or {}), self.estop_latched)
        st.save_state(self.state_path, saved)

    # Set or release the ESTOP latch in EEPROM (one byte, written only when it changes); returns
    # the time the write is done.
    def _write_latch(self, latched: bool) -> float:
        if latched == self.estop_latched:
            return max(self.ee_free_us, self.now_us)
        self.estop_latched = latched
        self._persist()
        return self._eeprom_write(1, self.now_us)

    # Queue `n` EEPROM byte writes at `t`; returns the time the last one is done.
    def _eeprom_write(self, n: int, t: float) -> float:
        self.ee_free_us = max(self.ee_free_us, t) + n * self.eeprom_us
        return self.ee_free_us

    # Largest table UPLOAD_BEGIN accepts now: the data region minus the stored table, and never
    # more than leaves the store's spare room beside it (so a big one can be replaced).
    def capacity(self) -> int:
        data = self.board.eeprom_bytes - EE_DATA_ADDR
        return min(data - (len(self.stored) if self.stored else 0), data - SPARE_TABLE_BYTES)

    # Longest request-to-reply time the firmware promises, scaled to this EEPROM's byte time.
    def ack_delay_max_ms(self) -> int:
        return max(20, math.ceil(ACK_DELAY_MAX_MS * self.opts.eeprom_ms / 3.3))

    # ---- simulated time -----------------------------------------------------------------------

    # Put host bytes on the line at the current simulated time.
    def host_write(self, data: bytes) -> None:
        self.to_device.send(data, self.now_us)

    # Bytes that have reached the host by the current simulated time.
    def host_read(self) -> bytes:
        return self.to_host.deliver(self.now_us)

    # Time the next byte reaches the host, if one is on the way.
    def next_output_us(self) -> float | None:
        return self.to_host.next_time()

    # Time the last byte now on its way reaches the host (the end of the current burst), or None.
    def burst_end_us(self) -> float | None:
        return self.to_host.last_time()

    # True when nothing will happen until the host sends something (no run, nothing pending).
    def quiescent(self) -> bool:
        return (
            self.state not in MOVING
            and not self.replies
            and not self.ring
            and not self.events
            and self.to_device.next_time() is None
            and self.to_host.pending(self.now_us) == 0
            and self.ee_free_us <= self.now_us
        )

    # Run every event up to and including simulated time `t_us`.
    def run_until(self, t_us: float) -> None:
        while True:
            t_rx = self.to_device.next_time()
            t_main = self.busy_until if self.ring else math.inf
            t_reply = self.replies[0][0] if self.replies else math.inf
            t_event = self._event_room_us() if self.events else math.inf
            t_quiet = self._upload_quiet_us()
            t_next = min(
                t_rx if t_rx is not None else math.inf,
                t_main,
                t_reply,
                t_event,
                t_quiet,
                self.next_tick_us,
            )
            if t_next > t_us:
                break
            self.now_us = t_next
            if t_reply == t_next:
                self._send_reply()
            elif t_rx == t_next:
                self._rx_byte(self.to_device.pop()[1])
            elif t_main == t_next:
                self._main_loop()
            elif t_event == t_next:
                self._flush_events()
            elif t_quiet == t_next:
                self._drop_quiet_upload()
            else:
                self._tick()
                self.next_tick_us += self.board.control_period_us
        self.now_us = max(self.now_us, t_us)

    # When a RECEIVING device drops its upload for quiet: UPLOAD_IDLE_TIMEOUT_MS after the last
    # upload frame or the end of the EEPROM writes its requests wait for, whichever is later
    # (inf: never).
    def _upload_quiet_us(self) -> float:
        if self.state != S.RECEIVING:
            return math.inf
        return max(self.upload_heard_us, self.ee_free_us) + UPLOAD_IDLE_US

    # The main loop's quiet-upload check (firmware Device::watch_upload): the staged bytes go,
    # the stored table stays, EVENT UPLOAD_TIMEOUT with the bytes received.
    def _drop_quiet_upload(self) -> None:
        received = len(self.staging or b"")
        self._end_upload()
        self._queue_event(g.EventCode.UPLOAD_TIMEOUT, received)
        self._flush_events()

    # A byte arrives: into the receive ring (or lost when it is full), then the main loop runs.
    def _rx_byte(self, byte: int) -> None:
        if len(self.ring) >= self.board.rx_ring_bytes:
            self.rx_overflow = min(self.rx_overflow + 1, 0xFFFF)
            return
        self.ring.append(byte)
        self._main_loop()

    # The main loop: parse ring bytes and dispatch frames until it empties or a request blocks;
    # then watch the bytes behind the waiting request for an ESTOP.
    def _main_loop(self) -> None:
        if self.ring and self.busy_until <= self.now_us:
            self.watch, self.watched = codec.Deframer(), 0  # the parser is at a frame boundary
        stats = self.responder.deframer.stats
        while self.ring and self.busy_until <= self.now_us:
            damaged = stats.bad_crc + stats.bad_frame
            for frame in self.responder.deframer.feed(bytes((self.ring.popleft(),))):
                self._on_frame(frame)
            if stats.bad_crc + stats.bad_frame != damaged:  # maybe a resent upload frame
                self.upload_heard_us = self.now_us
        if self.ring:
            self._watch_estop()

    # A valid ESTOP frame among the unread ring bytes acts now; the bytes stay in the ring, so the
    # frame is parsed and answered in order later (its second ESTOP changes nothing). Any payload
    # counts, as in the dispatcher.
    def _watch_estop(self) -> None:
        fresh = bytes(itertools.islice(self.ring, self.watched, None))
        self.watched = len(self.ring)
        if any(f.type == g.Estop.TYPE for f in self.watch.feed(fresh)):
            self._estop()
            self._flush_events()

    # ---- replies and async messages -----------------------------------------------------------

    # When the TX ring has room for a frame of `n` bytes other than TELEMETRY (firmware
    # Device::tx_room): one TELEMETRY's room stays free, and a reply leaves room for an EVENT
    # while one waits.
    def _room_us(self, n: int, reply: bool) -> float:
        need = n + TELEMETRY_WIRE_BYTES + (EVENT_WIRE_BYTES if reply and self.events else 0)
        room = self.to_host.time_when_pending_at_most(self.board.tx_ring_bytes - need)
        return max(self.now_us, room)

    # The first waiting reply goes out now if the TX ring still has its room (TELEMETRY or an
    # EVENT may have taken it since it was queued); else it waits for the room.
    def _send_reply(self) -> None:
        wire = self.replies[0][1]
        room = self._room_us(len(wire), True)
        if room > self.now_us:
            self.replies[0] = (room, wire)
            self.busy_until = max(self.busy_until, room)
            self.last_reply_us = max(self.last_reply_us, room)
            return
        self.to_host.send(self.replies.popleft()[1], self.now_us)

    # Queue reply bytes for `at` (after earlier replies, and once the TX ring has room for all
    # of them, by the rule of _room_us); the main loop serves nothing else until then.
    def _queue_reply(self, wire: bytes, at: float) -> None:
        room = self._room_us(len(wire), True)
        at = max(at, self.last_reply_us, room)
        self.last_reply_us = at
        self.busy_until = max(self.busy_until, at)
        if at <= self.now_us and not self.replies:
            self.to_host.send(wire, self.now_us)
        else:
            self.replies.append((at, wire))

    # Send an async message now with the next async counter.
    def _send_async(self, msg: object) -> None:
        self.to_host.send(self.responder.async_frame(msg), self.now_us)

    # Queue an EVENT stamped with the current run tick (state and faults are taken when it is
    # sent); a full queue drops it.
    def _queue_event(self, code: int, detail: int = 0) -> None:
        if len(self.events) < EVENT_QUEUE:
            self.events.append((int(code), as_i32(detail), self.run_tick & 0xFFFFFFFF))

    # When the TX ring will have room for an EVENT (the firmware's rule, _room_us).
    def _event_room_us(self) -> float:
        return self._room_us(EVENT_WIRE_BYTES, False)

    # Send queued EVENTs while the TX ring has room for them.
    def _flush_events(self) -> None:
        while self.events and self._event_room_us() <= self.now_us:
            code, detail, tick = self.events.popleft()
            self._send_async(
                g.Event(
                    code=code,
                    state=int(self.state),
                    fault_bits=int(self.fault_bits),
                    tick=tick,
                    detail=detail,
                )
            )

    # ---- dispatcher (the link rules of spec §4 are uktool.sim.responder's) ----------------

    # One valid frame: the responder applies session and sequence rules and calls _handle.
    def _on_frame(self, frame: codec.Frame) -> None:
        self.last_rx_us = self.now_us
        if frame.type in UPLOAD_TYPES:  # a duplicate too: the uploading host is alive
            self.upload_heard_us = self.now_us
        if self.run is not None:
            self.run.since_frame_ms = 0
        self._reply_at = self.now_us
        wire = self.responder.on_frame(frame)
        if wire:
            self._queue_reply(wire, self._reply_at)
        for code, detail in self._later:
            self._queue_event(code, detail)
        self._later.clear()
        self._flush_events()

    # Execute one request in the current state; returns its reply message. The order is the
    # firmware's (device_dispatch.cpp execute): the state first (noop: ACK; refused: its NAK),
    # then the payload length (BadLength: BAD_LENGTH), then the request itself.
    def _handle(self, msg: Any) -> object:
        name = msg.NAME
        if isinstance(msg, g.Estop):
            self._estop()
            return g.Ack()
        if isinstance(msg, g.Hello):
            return self._info()
        outcome = g.LEGALITY[name][self.state]
        if outcome == "noop":
            return g.Ack()
        if outcome != "ok":
            reply: object = g.Nak(E[outcome], 0)
        elif isinstance(msg, BadLength):
            reply = g.Nak(E.BAD_LENGTH, 0)
        else:
            reply = getattr(self, "_do_" + name.lower())(msg)
        if isinstance(reply, int):
            reply = g.Nak(reply, 0)
        if isinstance(reply, g.Nak) and name.startswith("UPLOAD_"):
            self._end_upload()
        return reply

    # INFO for HELLO (the responder fills in session_ok; HELLO does not abort an upload).
    def _info(self) -> object:
        major, minor, patch = (int(x) for x in ([*__version__.split("."), "0", "0"])[:3])
        return g.Info(
            protocol_version=g.PROTOCOL_VERSION,
            schema_hash=g.SCHEMA_HASH,
            fw_major=major,
            fw_minor=minor,
            fw_patch=patch,
            build_id=0,
            board=g.Board.EMULATOR,
            mcu_signature=0,
            control_period_us=self.board.control_period_us,
            table_capacity_bytes=min(self.capacity(), 0xFFFF),
            rx_window_bytes=self.board.rx_window_bytes,
            max_frame_bytes=codec.MAX_FRAME_BYTES,
            ack_delay_max_ms=self.ack_delay_max_ms(),
            param_count=len(g.PARAMS),
            session_ok=0,
        )

    # Leave RECEIVING: back to READY with a stored table, else IDLE.
    def _end_upload(self) -> None:
        self.staging = None
        if self.state == S.RECEIVING:
            self.state = S.READY if self.stored else S.IDLE

    # Answer the current request once `n` EEPROM bytes (queued from `start`) are written.
    def _after_writes(self, n: int, start: float | None = None) -> None:
        self._reply_at = self._eeprom_write(n, self.now_us if start is None else start)

    def _do_ping(self, msg: g.Ping) -> object:
        """PING: an ACK (the frame itself already refreshed the link timer)."""
        return g.Ack()

    def _do_status_get(self, msg: g.StatusGet) -> object:
        """STATUS_GET: the state, faults, stored table and counters."""
        stats = self.responder.deframer.stats
        return g.Status(
            state=int(self.state),
            fault_bits=int(self.fault_bits),
            table_len=len(self.stored) if self.stored else 0,
            table_crc32=zlib.crc32(self.stored[:-4]) if self.stored else 0,
            run_tick=self.run_tick & 0xFFFFFFFF,
            uptime_ms=int((self.now_us - self.boot_us) // 1000) & 0xFFFFFFFF,
            rx_bad_crc=min(stats.bad_crc, 0xFFFF),
            rx_bad_frame=min(stats.bad_frame, 0xFFFF),
            rx_overflow=self.rx_overflow,
            seq_gaps=min(self.responder.stats.seq_gaps, 0xFFFF),
        )

    def _do_upload_begin(self, msg: g.UploadBegin) -> object:
        """UPLOAD_BEGIN: check the size, invalidate the spare slot record, start staging."""
        self._end_upload()
        if msg.total_len == 0 or msg.total_len > self.capacity():
            return E.TOO_LARGE
        self.staging = bytearray()
        self.upload_total, self.upload_crc = msg.total_len, msg.crc32
        self.state = S.RECEIVING
        self._after_writes(1)
        return g.Ack()

    def _do_upload_data(self, msg: g.UploadData) -> object:
        """UPLOAD_DATA: append the chunk; answered once its bytes are written to EEPROM."""
        assert self.staging is not None  # legal only in RECEIVING, which always has staging
        if len(self.staging) + len(msg.data) > self.upload_total:
            return E.OVERFLOW
        self.staging += msg.data
        self._after_writes(len(msg.data))
        return g.Ack()

    def _do_upload_commit(self, msg: g.UploadCommit) -> object:
        """UPLOAD_COMMIT: length, CRC-32 and header checks, then the slot switch."""
        assert self.staging is not None  # legal only in RECEIVING, which always has staging
        if len(self.staging) != self.upload_total:
            return E.LENGTH_MISMATCH
        data = bytes(self.staging)
        if zlib.crc32(data[:-4]) != self.upload_crc:
            return E.CRC_MISMATCH
        code = self._table_error(data)
        if code != E.OK:
            return code
        # The firmware checked the table and folded its CRC-32 as the chunks arrived: the commit
        # only compares, then writes the slot record once the data bytes are written.
        self._after_writes(EE_RECORD_BYTES)
        self.stored, self.staging = data, None
        self.state = S.READY
        self._persist()
        return g.Ack()

    def _do_upload_abort(self, msg: g.UploadAbort) -> object:
        """UPLOAD_ABORT: drop the staged bytes; the stored table stays."""
        self._end_upload()
        return g.Ack()

    def _do_run(self, msg: g.Run) -> object:
        """RUN: the named table must be the stored one and still fit the device's parameters."""
        assert self.stored is not None  # legal only in READY, which always has a stored table
        if msg.table_crc32 != zlib.crc32(self.stored[:-4]):
            return E.TABLE_MISMATCH
        code = self._table_error(self.stored)
        if code != E.OK:
            return code
        self._run_start(Run(decode_device_table(self.stored, "stored table")), msg.table_crc32)
        return g.Ack()

    def _do_stream_begin(self, msg: g.StreamBegin) -> object:
        """STREAM_BEGIN: RUNNING with an empty stream queue, motors off until it is full; waits
        for EEPROM writes in progress (the firmware's queue is the EEPROM writer's buffer)."""
        code = begin_refusal(msg.total_len)
        if code:
            return code
        self._reply_at = max(self.ee_free_us, self.now_us)
        self.stream = StreamQueue(
            msg.total_len, msg.crc32, self.board.control_period_us, self.params["counts_per_rev"]
        )
        self.run = None
        self.run_tick = 0
        self.state = S.RUNNING
        return g.Ack()

    def _do_stream_data(self, msg: g.StreamData) -> object:
        """STREAM_DATA: take and check the chunk (or refuse it STREAM_FULL, changing nothing);
        the chunk that fills the queue, or completes the table, starts the run. A chunk that
        fails a check ends the stream: before motion back to READY/IDLE, after it the STOP
        ramp."""
        stream = self.stream
        if stream is None or stream.underrun:
            return E.ILLEGAL_STATE  # a stored table's run, or one that already starved
        code = stream.offer(msg.offset, bytes(msg.data))
        if code == E.STREAM_FULL:
            return code
        if code:
            self._end_stream()
            return code
        if stream.checked:  # the fewest bytes queued since the run started (all, before it)
            lowest = stream.total_len if stream.lowest_fill is None else stream.lowest_fill
            self._later.append((g.EventCode.STREAM_DONE, lowest))
        if self.run is None and stream.ready:
            run = Run(None)
            run.executor = stream.start()
            self._run_start(run, stream.crc32)
        return g.Ack()

    # A streamed run's chunk failed its checks: before motion the stream is dropped (READY or
    # IDLE, nothing moved), after it the STOP ramp runs as for STOP.
    def _end_stream(self) -> None:
        if self.run is None:
            self.stream = None
            self.state = S.READY if self.stored else S.IDLE
            return
        self.stream = None
        self.state = S.STOPPING
        self.run.begin_stop(self.params["stop_ramp"])

    # The start of a run (RUN, or a streamed table whose queue is full): tick and counts from 0,
    # RUNNING, EVENT RUN_STARTED after the reply.
    def _run_start(self, run: Run, crc32: int) -> None:
        self.run = run
        self._advance_plant()
        self.counts_prev = self._counts()
        self.run_tick = 0
        self.body.run_started()
        self.state = S.RUNNING
        self.tx_dropped = False
        self._later.append((g.EventCode.RUN_STARTED, crc32))

    def _do_stop(self, msg: g.Stop) -> object:
        """STOP while RUNNING or DRIVING: ramp to zero from the next tick; open loop (PWM
        DRIVE), motors off at once."""
        if self.run is not None and self.run.open_loop:
            self._end_drive(g.EventCode.STOPPED)
            return g.Ack()
        if self.run is None and self.stream is not None:  # a stream still filling: nothing moved
            self.stream = None
            self.state = S.READY if self.stored else S.IDLE
            self._queue_event(g.EventCode.STOPPED, 0)
            return g.Ack()
        self.stream = None  # a streamed run takes no more bytes
        self.state = S.STOPPING
        if self.run is not None:
            self.run.begin_stop(self.params["stop_ramp"])
        return g.Ack()

    def _do_drive(self, msg: g.Drive) -> object:
        """DRIVE: bounds, then DRIVING from IDLE/READY (tick and counts from 0) or new setpoints
        of the same mode."""
        code = _drive_refusal(msg)
        if code:
            return code
        if self.state == S.DRIVING:
            assert self.run is not None and self.run.drive is not None  # DRIVING has both
            if self.run.drive.mode != msg.mode:
                return E.ILLEGAL_STATE
            self.run.drive = DriveSetpoints(msg.mode, [msg.left, msg.right], msg.hold_ms)
            return g.Ack()
        self.run = Run(None, DriveSetpoints(msg.mode, [msg.left, msg.right], msg.hold_ms))
        self._advance_plant()
        self.counts_prev = self._counts()
        self.run_tick = 0
        self.body.run_started()
        self.state = S.DRIVING
        self.tx_dropped = False
        return g.Ack()

    # Open-loop DRIVING ends (STOP, hold expired): motors off at once, READY or IDLE, `event`.
    def _end_drive(self, event: int) -> None:
        self._set_duty((0, 0))
        self.state = S.READY if self.stored else S.IDLE
        self._queue_event(event, self.run_tick)

    def _do_clear_fault(self, msg: g.ClearFault) -> object:
        """CLEAR_FAULT: clear the fault bits and leave FAULT; refused while the ESTOP is latched."""
        if self.fault_bits & g.Fault.ESTOP:
            return E.FAULT_ACTIVE
        self._leave_fault(g.EventCode.FAULT_CLEARED)
        return g.Ack()

    def _do_estop_clear(self, msg: g.EstopClear) -> object:
        """ESTOP_CLEAR: release the latch (answered once its byte is written), then leave FAULT."""
        self._reply_at = self._write_latch(False)
        self._leave_fault(g.EventCode.ESTOP_CLEARED)
        return g.Ack()

    # Every fault bit cleared, READY or IDLE, `event` with the bits that were set.
    def _leave_fault(self, event: int) -> None:
        cleared = self.fault_bits
        self.fault_bits = 0
        self.state = S.READY if self.stored else S.IDLE
        self._later.append((event, cleared))

    def _do_param_get(self, msg: g.ParamGet) -> object:
        """PARAM_GET: the current value."""
        if msg.param_id not in PARAMS:
            return E.BAD_PARAM_ID
        return g.ParamValue(param_id=msg.param_id, value=self.params[PARAMS[msg.param_id][1]])

    def _do_param_set(self, msg: g.ParamSet) -> object:
        """PARAM_SET: range check, store in RAM and EEPROM, echo the stored value."""
        p = PARAMS.get(msg.param_id)
        if p is None:
            return E.BAD_PARAM_ID
        if not p[4] <= msg.value <= p[5]:
            return E.OUT_OF_RANGE
        self._save_params({**self.params, p[1]: msg.value})
        return g.ParamValue(param_id=p[0], value=msg.value)

    def _do_param_defaults(self, msg: g.ParamDefaults) -> object:
        """PARAM_DEFAULTS: every parameter back to its default."""
        self._save_params({p[1]: p[6] for p in g.PARAMS})
        return g.Ack()

    # Store new parameter values into the other slot (firmware Store::params_save): its first
    # byte cleared, the block, then the first byte again; EEPROM cost = the bytes written (those
    # that already hold their value are skipped, as the firmware's writer does).
    def _save_params(self, new: dict[str, int]) -> None:
        target = 1 - self.param_slot
        block = _params_block(new, (self.param_seq + 1) & 0xFF)
        old = self.param_slots[target] or b"\xff" * len(block)
        changed = sum(a != b for a, b in zip(old[1:], block[1:], strict=True))
        changed += (old[0] != 0) + 1  # the slot invalidated, then validated by its last write
        self.param_slots[target] = block
        self.param_slot, self.param_seq = target, (self.param_seq + 1) & 0xFF
        self.params = new
        self.params_saved = dict(new)
        self.fault_bits &= ~g.Fault.PARAMS_CORRUPT  # the host wrote them: no longer defaults
        self._persist()
        self._after_writes(changed)

    # ---- motors, ticks, faults ----------------------------------------------------------------

    # Raw encoder counts of both wheels, latched at a tick (hal::tick_counts): polarity bit 5
    # swaps the inputs, here so that the counts a RUN or DRIVE starts from are in the same order
    # as every tick's.
    def _counts(self) -> tuple[int, int]:
        counts = (self.body.counts(0), self.body.counts(1))
        return (counts[1], counts[0]) if self.params["polarity"] & SWAP_ENCODERS else counts

    # The ideal plant's state (the body's; without a world the only plant there is).
    @property
    def plant_state(self) -> pm.PlantState:
        return self.body.state

    # Bring the plant up to the current time with the PWM it has been driven with.
    def _advance_plant(self) -> None:
        self.body.advance(self.duty, self.now_us / 1e6)

    # Set both PWM commands now (polarity bits 2 and 3 invert the motors, bit 4 sends each
    # wheel's command to the other channel).
    def _set_duty(self, pwm: tuple[int, int]) -> None:
        self._advance_plant()
        pol = self.params["polarity"]
        self.pwm = pwm
        duty = (duty_of(pwm[0], bool(pol & 4)), duty_of(pwm[1], bool(pol & 8)))
        self.duty = (duty[1], duty[0]) if pol & SWAP_MOTORS else duty

    # ESTOP: motors off in the handler, fault bit, FAULT, EVENT; then the latch to EEPROM (the
    # firmware writes it from the main loop after the motors are off; it delays no reply).
    def _estop(self) -> None:
        self._set_duty((0, 0))
        self._fault(g.Fault.ESTOP)
        self._write_latch(True)

    # Latch fault bits, motors off, FAULT, and say so when a bit is new.
    def _fault(self, bits: int) -> None:
        self._set_duty((0, 0))
        if self.state == S.RECEIVING:
            self.staging = None
        new = bits & ~self.fault_bits
        self.fault_bits |= bits
        self.state = S.FAULT
        self.stream = None
        if new:
            self._queue_event(g.EventCode.FAULT_RAISED, new)

    # One control tick: encoder deltas, and the run part when RUNNING, STOPPING or DRIVING.
    def _tick(self) -> None:
        self._advance_plant()
        counts = self._counts()  # bit 5 swapped them
        pol = self.params["polarity"]  # bits 0 and 1 invert the encoders' direction
        left, right = (
            as_i32(
                -(counts[w] - self.counts_prev[w])
                if pol & (1 << w)
                else counts[w] - self.counts_prev[w]
            )
            for w in (0, 1)
        )
        delta = (left, right)
        self.counts_prev = counts
        if self.state in MOVING and self.run is not None:
            self._run_tick(delta)
        self._flush_events()  # the end of the firmware's main-loop pass

    # The run part of a tick (Device::control_tick after the measurement).
    def _run_tick(self, delta: tuple[int, int]) -> None:
        run = self.run
        assert run is not None  # called by _tick only while a run exists
        stream = self.stream
        if stream is not None and self.state == S.RUNNING and stream.starved():
            self._underrun(run, stream)
        res = run.step(
            delta,
            PHASES[self.state],
            self._gains(),
            self.params,
            self.board.control_period_us // 1000,
        )
        self.run_tick = run.tick
        self.body.tick(run.tick, self.board.control_period_us / 1e6)
        self._set_duty(res.pwm)
        if res.fault_bits:
            self._fault(res.fault_bits)
        elif res.table_done:
            self._queue_event(g.EventCode.TABLE_DONE, run.tick)
            self.state = S.STOPPING
            run.begin_stop(self.params["stop_ramp"])
        elif res.ramp_done and stream is not None and stream.underrun:
            self._fault(0)  # at standstill: motors off, FAULT (the bit is latched already)
            self._queue_event(g.EventCode.FAULT_RAISED, g.Fault.UNDERRUN)
        elif res.ramp_done:
            self._set_duty((0, 0))
            self.state = S.READY if self.stored else S.IDLE
            self.stream = None
            self._queue_event(g.EventCode.STOPPED, run.tick)
        elif res.drive_timeout and run.open_loop:
            self._end_drive(g.EventCode.DRIVE_TIMEOUT)
        elif res.drive_timeout:
            self._queue_event(g.EventCode.DRIVE_TIMEOUT, run.tick)
            self.state = S.STOPPING
            run.begin_stop(self.params["stop_ramp"])
        if res.send:
            self._telemetry(res.flags)
        if self.stream is not None and self.state == S.RUNNING:
            self.stream.pump()  # the firmware's prefetch between ticks

    # A streamed run starved (firmware Device::underrun): the STOP ramp from this tick, the
    # UNDERRUN bit at once (STATUS), EVENT STREAM_UNDERRUN; FAULT once the wheels stand still.
    def _underrun(self, run: Run, stream: StreamQueue) -> None:
        stream.underrun = True
        self.fault_bits |= g.Fault.UNDERRUN
        self._queue_event(g.EventCode.STREAM_UNDERRUN, stream.received)
        self.state = S.STOPPING
        run.begin_stop(self.params["stop_ramp"])

    # Gains of both wheels from the parameters.
    def _gains(self) -> tuple[Gains, Gains]:
        p = self.params
        left, right = (
            Gains(p["kp"], p["ki"], p["kx"], p[f"ff_{s}"], p[f"deadband_{s}"], p["pwm_limit"])
            for s in ("left", "right")
        )
        return left, right

    # TELEMETRY of this tick, skipped (and flagged in the next one) when the TX ring is too full:
    # never while the other frames leave its room (_room_us).
    def _telemetry(self, flags: int) -> None:
        run = self.run
        assert run is not None  # called by _run_tick only
        if self.tx_dropped:
            flags |= g.TelemetryFlag.TX_DROPPED
        fields = {"tick": run.tick & 0xFFFFFFFF, "state": int(self.state), "flags": int(flags)}
        measured_only = self.state == S.DRIVING and run.open_loop  # no reference open loop
        for w, side in enumerate(("left", "right")):
            fields.update(
                {
                    f"{side}_ref_counts": run.meas_counts[w]
                    if measured_only
                    else run.ref_counts(w),
                    f"{side}_meas_counts": run.meas_counts[w],
                    f"{side}_ref_rate_q16": run.ref_rate_q16[w],
                    f"{side}_meas_rate_q16": run.meas_rate_q16[w],
                    f"{side}_pwm": self.pwm[w],
                }
            )
        free = self.board.tx_ring_bytes - self.to_host.pending(self.now_us)
        if free < TELEMETRY_WIRE_BYTES:
            self.tx_dropped = True
            return
        self.tx_dropped = False
        self._send_async(g.Telemetry(**fields))


# Why a DRIVE is refused before it acts (firmware Device::drive_refusal): 0 when it is not.
def _drive_refusal(msg: g.Drive) -> int:
    try:
        limit = DRIVE_LIMITS[g.DriveMode(msg.mode)]
    except ValueError:
        return E.OUT_OF_RANGE
    if not 1 <= msg.hold_ms <= g.DRIVE_HOLD_MS_MAX:
        return E.OUT_OF_RANGE
    if abs(msg.left) > limit or abs(msg.right) > limit:
        return E.OUT_OF_RANGE
    return 0


# Bytes of each storage type in a parameter slot (firmware store.cpp param_bytes).
_TYPE_FORMAT = {"u8": "<B", "i8": "<b", "u16": "<H", "i16": "<h", "u32": "<I", "i32": "<i"}


# A firmware parameter slot's bytes: 'U' 'P' version 3, count, sequence, each value LE in its
# storage type's size, CRC-16.
def _params_block(params: dict[str, int], seq: int) -> bytes:
    body = bytes((ord("U"), ord("P"), PARAMS_VERSION, len(g.PARAMS), seq & 0xFF))
    body += b"".join(struct.pack(_TYPE_FORMAT[p[2]], params[p[1]]) for p in g.PARAMS)
    return body + struct.pack("<H", crc16(body))
