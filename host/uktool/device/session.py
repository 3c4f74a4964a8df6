"""The host's handle on one robot: open a port, handshake, upload, run, stop, parameters, telemetry.

I/O lives here, in ports.py (opening the port) and in uktool.wire.link; everything a command needs
from a device goes through Device.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from uktool import progress
from uktool.device import diagnose
from uktool.device.capacity import Capacity
from uktool.device.estop import EstopLatched, estop_latched
from uktool.device.ports import BAUD, open_stream, resolve_port
from uktool.errors import DeviceError
from uktool.trajectory.standstill import standstill_like
from uktool.wire import generated as g
from uktool.wire.codec import upload_requests
from uktool.wire.crc import table_crc32
from uktool.wire.link import Link, LinkError, LinkTimeout, NakError, Pending, check_compatible

BOOT_WAIT_S = g.LINK["boot_wait_ms"] / 1000.0
HELLO_ATTEMPTS = g.LINK["hello_attempts"]  # HELLOs sent before the handshake fails
EARLY_BYTES_MAX = 4096  # of what a board says during the boot wait, kept for the diagnosis
SILENCE_PROBE_S = 1.0  # no async message for this long mid-run: check the session still stands
STOP_MARGIN_TICKS = 10  # beyond the device's stop deadline (STATUS.run_tick) before ESTOP
STOP_WALL_S = 5.0  # ESTOP also when a stop takes this long on the wall clock (a stuck device)
# name -> (id, name, type, unit, min, max, default, format), as in the protocol definition
PARAMS_BY_NAME = {p[1]: p for p in g.PARAMS}
MOVING_STATES = (g.State.RUNNING, g.State.STOPPING, g.State.DRIVING)  # the motors may be on
# Largest |left|, |right| of a DRIVE per mode, as the device checks them.
DRIVE_LIMITS = {g.DriveMode.RATE: g.DRIVE_RATE_MAX_Q16, g.DriveMode.PWM: g.PWM_FULL_SCALE}


# Why a device whose stored parameters were corrupt at boot is not run, and what to do.
def params_corrupt_message(port: str) -> str:
    return (
        f"{port}: the stored parameters failed their check at boot (PARAMS_CORRUPT); the device "
        "runs on defaults, whose encoder polarity and gains may not suit this robot: restore "
        "them with `uktool config restore BACKUP.json` (or set each with `uktool config set`) "
        "before running"
    )


class DeviceReset(DeviceError):
    """The device restarted (EVENT BOOT, or NO_SESSION for a session it had): the exchange in
    progress is lost; the next request on the same Device opens a new session first."""


@dataclass(frozen=True)
class UploadResult:
    """What an upload did: bytes sent (0 when skipped), wall time, and the stored table's CRC."""

    size_bytes: int
    crc32: int
    seconds: float
    skipped: bool
    retransmits: int = 0

    @property
    def bytes_per_s(self) -> float:
        """Table bytes per second of wall time (0 for a skipped upload)."""
        return self.size_bytes / self.seconds if self.seconds > 0 and not self.skipped else 0.0


# True for ports whose opening pulses DTR and resets an Uno/Nano (real serial devices).
def resets_on_open(port: str) -> bool:
    return "://" not in port


class Device:
    """A session with one device: every method is a complete, checked exchange."""

    def __init__(self, stream: Any, port: str, *, link: Link | None = None):
        self.stream = stream
        self.port = port
        self.link = link or Link(stream, where=port)
        self.info: g.Info | None = None
        self.baud = BAUD  # the line rate the port was opened at
        self._restarts_known = (0, 0)  # the link's (boots, NO_SESSION) counts at the last HELLO
        self._reconnect = False  # a restart was reported: HELLO before the next request

    # Open `port` (or find the board), wait out a DTR reset, handshake and check the schema.
    # `baud`: the line rate (None: the firmware's default, 115200). A spinner shows the wait.
    @classmethod
    def open(
        cls, port: str | None = None, *, baud: int | None = None, boot_wait_s: float | None = None
    ) -> Device:
        port = resolve_port(port)
        baud = BAUD if baud is None else baud
        with progress.waiting(f"connecting to {port}"):
            stream = open_stream(port, baud)
            dev = cls(stream, port)
            dev.baud = baud
            try:
                dev._connect(boot_wait_s)
            except BaseException:
                dev.close()
                raise
        return dev

    # Wait out a DTR reset (keeping what the board says meanwhile), then HELLO; a handshake
    # that fails is diagnosed: silence, an echo, text, a bootloader, another rate (diagnose.py).
    def _connect(self, boot_wait_s: float | None) -> None:
        wait = BOOT_WAIT_S if boot_wait_s is None and resets_on_open(self.port) else boot_wait_s
        early = b""
        if wait:
            progress.note(f"waiting {wait:g} s for the board to boot")
            time.sleep(wait)
            early = self.stream.read(min(self.stream.in_waiting or 0, EARLY_BYTES_MAX))
            self.stream.reset_input_buffer()
        progress.note(f"HELLO, up to {HELLO_ATTEMPTS} tries")
        try:
            self._hello()
        except LinkTimeout:
            progress.note(f"no answer to HELLO: diagnosing {self.port}")
            why = diagnose.no_hello(self.stream, self.port, self.baud, early)
            raise DeviceError(
                f"no answer to HELLO on {self.port} after {HELLO_ATTEMPTS} tries: {why}"
            ) from None
        except LinkError as exc:
            raise self._hello_failed(exc) from None

    # HELLO: learn the device's limits and refuse a device built from another definition.
    def hello(self) -> g.Info:
        try:
            return self._hello()
        except LinkError as exc:
            raise self._hello_failed(exc) from None

    # The error for a handshake that failed on a port that answered before.
    def _hello_failed(self, exc: LinkError) -> DeviceError:
        return DeviceError(
            f"no answer to HELLO on {self.port} ({exc}); is the firmware "
            f"flashed and its `baud` parameter {self.baud} (--baud)?"
        )

    # The handshake itself; LinkError when nothing answers.
    def _hello(self) -> g.Info:
        info = self.link.hello(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH), attempts=HELLO_ATTEMPTS)
        check_compatible(info, where=self.port)
        self.info = info
        self._restarts_known = self._restart_counts()
        self._reconnect = False
        return info

    # The link's evidence of device restarts: EVENT BOOT frames and NO_SESSION refusals.
    def _restart_counts(self) -> tuple[int, int]:
        return (self.link.boots_seen, self.link.no_session_naks)

    # True when the device restarted since the last HELLO.
    def restarted(self) -> bool:
        """Whether an EVENT BOOT or a NO_SESSION refusal arrived since the session opened."""
        return self._restart_counts() != self._restarts_known

    # The one-line error for a restart noticed during `what`; later requests reconnect first.
    def _reset_error(self, what: str, consequence: str | Callable[[], str] = "") -> DeviceReset:
        boots = self.link.boots_seen - self._restarts_known[0]
        evidence = "EVENT BOOT received" if boots else "it answered NO_SESSION"
        if callable(consequence):
            consequence = consequence()
        self._reconnect = True
        return DeviceReset(
            f"{self.port}: the device restarted during {what} ({evidence}); "
            f"its session was lost{consequence}; the next command reconnects"
        )

    # Close the port (the device keeps whatever it was doing; callers stop it first).
    def close(self) -> None:
        with contextlib.suppress(Exception):  # a broken port must not mask the real error
            self.stream.close()

    def __enter__(self) -> Device:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # One request and its reply, refusals raised as DeviceError naming the port. A restart of the
    # device is reported once (DeviceReset); the request after that opens a new session first.
    def request(self, msg: Any, timeout_s: float | None = 10.0) -> Any:
        if self._reconnect:
            self.hello()
        try:
            reply = self.link.request(msg, timeout_s=timeout_s)
        except NakError as exc:
            if exc.error == g.ErrorCode.NO_SESSION or self.restarted():
                raise self._reset_error(msg.NAME) from None
            self._raise_if_latched(exc)
            raise
        if self.restarted() and msg.NAME not in ("HELLO", "STATUS_GET", "PING"):
            raise self._reset_error(msg.NAME)
        return reply

    # A FAULT_ACTIVE refusal from a device whose ESTOP is latched: say so and name the fix.
    def _raise_if_latched(self, exc: NakError) -> None:
        if exc.error == g.ErrorCode.FAULT_ACTIVE and estop_latched(self.status()):
            raise EstopLatched(exc.request, self.port) from None

    # The device's state, stored table and counters.
    def status(self) -> g.Status:
        return self.request(g.StatusGet())

    # Upload a table: skip when the device already holds it (unless forced), else stream it
    # through the window, then check the device's STATUS names exactly this table.
    # With `make_room`, a table that fits only once the stored one is gone replaces it by the
    # smallest (stand-still) table first: then a failed upload leaves that, not the old table.
    def upload(
        self,
        table: bytes,
        *,
        force: bool = False,
        make_room: bool = False,
        progress: Callable[[int, int], None] | None = None,
    ) -> UploadResult:
        crc = table_crc32(table)
        before = self.status()
        if not force and before.table_crc32 == crc and before.table_len == len(table):
            return UploadResult(len(table), crc, 0.0, True)
        if self._check_capacity(len(table), make_room):
            self._make_room(table)
        msgs = upload_requests(table, self.info.max_frame_bytes if self.info else 64)
        sizes = [len(m.data) if isinstance(m, g.UploadData) else 0 for m in msgs]
        retrans0 = self.link.stats.retransmits
        start = time.monotonic()
        report = _progress_reporter(sizes, len(table), progress)
        try:
            pendings = self.link.pipeline(
                msgs, timeout_s=60.0 + len(table) * 0.01, on_progress=report
            )
            seconds = time.monotonic() - start
            _raise_first_refusal(pendings, self.port)
        except LinkError as exc:
            if self.restarted():
                raise self._reset_error("the upload", lambda: self._kept_table(before)) from None
            if isinstance(exc, NakError):
                self._raise_if_latched(exc)
            raise
        if self.restarted():
            raise self._reset_error("the upload", lambda: self._kept_table(before))
        after = self.status()
        if after.table_crc32 != crc or after.table_len != len(table):
            raise DeviceError(
                f"{self.port}: upload not verified: device holds "
                f"{after.table_len} bytes CRC 0x{after.table_crc32:08X}, "
                f"sent {len(table)} bytes CRC 0x{crc:08X}"
            )
        return UploadResult(len(table), crc, seconds, False, self.link.stats.retransmits - retrans0)

    # After a restart during an upload: reconnect and say which table the device kept.
    def _kept_table(self, before: g.Status) -> str:
        try:
            self.hello()
            held = self.status()
        except DeviceError:
            return ""
        self._reconnect = True  # report once, reconnect again for the next command
        if (held.table_len, held.table_crc32) == (before.table_len, before.table_crc32):
            return (
                f"; the upload was not committed, the device keeps its previous table "
                f"({held.table_len} bytes, CRC 0x{held.table_crc32:08X})"
            )
        return (
            f"; the device now holds {held.table_len} bytes, CRC 0x{held.table_crc32:08X}"
            if held.table_len
            else "; the device holds no table"
        )

    # Refuse before sending anything when the table cannot fit the device. The capacity is the
    # free EEPROM beside the stored table (both must coexist until commit), so ask afresh.
    # Returns True when the table fits only once the stored one is swapped for a stand-still
    # table and `make_room` allows that.
    def _check_capacity(self, size: int, make_room: bool = False) -> bool:
        cap = self.hello().table_capacity_bytes
        if size <= cap:
            return False
        room = Capacity(cap, self.status().table_len)
        if room.stored_bytes and room.fits_replacing(size):
            if make_room:
                return True
            raise DeviceError(
                f"{self.port}: table of {size} bytes does not fit beside the "
                f"stored {room.stored_bytes}-byte table ({cap} bytes free); "
                "upload with --replace to swap the stored table for a stand-still "
                "one first"
            )
        raise DeviceError(
            f"{self.port}: table of {size} bytes does not fit the device's "
            f"capacity of {cap} bytes; compile with a looser --tolerance-mm-s"
        )

    # Replace the stored table by the smallest valid table, for the device's period and encoder.
    def _make_room(self, table: bytes) -> None:
        park = standstill_like(table)
        pend = self.link.pipeline(
            upload_requests(park, self.info.max_frame_bytes if self.info else 64)
        )
        _raise_first_refusal(pend, self.port)

    # Start the stored table; `table_crc32` must name it (STATUS.table_crc32 if None). Refused
    # while the device runs on defaults because its stored parameters were corrupt at boot.
    def run(self, table_crc32: int | None = None) -> int:
        st = self.status()
        if st.fault_bits & g.Fault.PARAMS_CORRUPT:
            raise DeviceError(params_corrupt_message(self.port))
        crc = st.table_crc32 if table_crc32 is None else table_crc32
        self.request(g.Run(crc))
        return crc

    # Controlled stop; with `wait`, return once the device reports the motors off. A device still
    # running or stopping past its own stop deadline (STOP_DEADLINE_TICKS of its run ticks, plus
    # STOP_MARGIN_TICKS; or STOP_WALL_S on the wall clock) gets an ESTOP and a DeviceError.
    def stop(self, wait: bool = True, timeout_s: float = STOP_WALL_S) -> g.Status:
        self.request(g.Stop())
        first = self.status()
        deadline = time.monotonic() + timeout_s
        st = first
        while True:
            if not wait or st.state not in MOVING_STATES:
                return st
            ticks = (st.run_tick - first.run_tick) & 0xFFFFFFFF
            if ticks > g.STOP_DEADLINE_TICKS + STOP_MARGIN_TICKS or time.monotonic() > deadline:
                was = g.State(st.state).name
                now = g.State(self.estop().state).name
                raise DeviceError(
                    f"{self.port}: still {was} {ticks} ticks after STOP: sent ESTOP, "
                    f"the device is {now}"
                )
            self.link.poll(0.02)
            st = self.status()

    # One streamed setpoint pair (DRIVE), returning once the device ACKs it. RATE: Q16.16 wheel
    # rates in counts per tick, tracked by the controller; PWM: open-loop commands in
    # PWM_FULL_SCALE units. From IDLE/READY the device enters DRIVING; each setpoint holds for
    # `hold_ms`, so call again within that or the device stops the wheels itself (EVENT
    # DRIVE_TIMEOUT). Changing mode needs stop() first (else ILLEGAL_STATE). TELEMETRY and EVENT
    # frames arriving meanwhile stay queued for messages(). Bad values raise DeviceError and
    # send nothing. Unlike run(), this does not ask for STATUS first (it is called at teleop
    # rate): callers check STATUS.fault_bits for PARAMS_CORRUPT once before driving.
    def drive(self, mode: g.DriveMode | int, left: int, right: int, hold_ms: int) -> None:
        check_drive(mode, left, right, hold_ms, self.port)
        self.request(g.Drive(int(mode), int(left), int(right), int(hold_ms)))

    # Async messages (TELEMETRY, EVENT) that arrive within `poll_s`, oldest first: for callers
    # that interleave the device with other input (messages() blocks until one arrives).
    def take_messages(self, poll_s: float) -> list[Any]:
        self.link.poll(poll_s)
        return [msg for _seq, msg in self.link.take_async()]

    # Emergency stop: motors off at once, device latched in FAULT.
    def estop(self) -> g.Status:
        self.request(g.Estop())
        return self.status()

    # Leave FAULT (refused while the ESTOP is latched: that takes estop_clear()).
    def clear_fault(self) -> g.Status:
        self.request(g.ClearFault())
        return self.status()

    # Release a latched ESTOP (the device answers once its EEPROM holds the release) and leave
    # FAULT, every fault bit cleared.
    def estop_clear(self) -> g.Status:
        self.request(g.EstopClear())
        return self.status()

    # Read one parameter by name (raw integer in the parameter's own format).
    def param_get(self, name: str) -> int:
        return self.request(g.ParamGet(param_spec(name)[0])).value

    # Write one parameter by name, checked against the definition's range first.
    def param_set(self, name: str, value: int) -> int:
        spec = param_spec(name)
        if not spec[4] <= value <= spec[5]:
            raise DeviceError(f"parameter {name}: must be in [{spec[4]}, {spec[5]}], got {value}")
        return self.request(g.ParamSet(spec[0], int(value))).value

    # Every parameter the device has, by name.
    def params(self) -> dict[str, int]:
        return {p[1]: self.request(g.ParamGet(p[0])).value for p in g.PARAMS}

    # Async messages (TELEMETRY, EVENT) as they arrive; PING every `keepalive_s` if set.
    def messages(self, *, keepalive_s: float | None = None, poll_s: float = 0.01) -> Iterator[Any]:
        last_ping = last_msg = time.monotonic()
        running = False  # the last TELEMETRY said RUNNING or STOPPING
        while True:
            self.link.poll(poll_s)
            for _seq, msg in self.link.take_async():
                last_msg = time.monotonic()
                if isinstance(msg, g.Telemetry):
                    running = msg.state in MOVING_STATES
                yield msg
            if self.restarted() and not self._reconnect:
                raise self._reset_error("the run", " and its motors are off (reset state)")
            now = time.monotonic()
            # Telemetry stopped mid-run without an EVENT: ask for a parameter, which needs a
            # session, so a restarted device answers NO_SESSION (its EVENT BOOT may have been
            # lost on the line; PING and STATUS_GET would be served without a session).
            if running and now - last_msg >= SILENCE_PROBE_S:
                if self.link.idle:
                    self.link.submit(g.ParamGet(g.PARAMS[0][0]))
                last_msg = now
            if keepalive_s and now - last_ping >= keepalive_s:
                if self.link.idle:
                    self.link.submit(g.Ping())
                last_ping = now


# Refuse a DRIVE the device would refuse (OUT_OF_RANGE), before anything is sent.
def check_drive(mode: int, left: int, right: int, hold_ms: int, where: str) -> None:
    try:
        limit = DRIVE_LIMITS[g.DriveMode(mode)]
    except ValueError:
        raise DeviceError(f"{where}: DRIVE mode must be RATE (0) or PWM (1), got {mode}") from None
    for name, value in (("left", left), ("right", right)):
        if not -limit <= value <= limit:
            raise DeviceError(
                f"{where}: DRIVE {g.DriveMode(mode).name} {name} must be in "
                f"[{-limit}, {limit}], got {value}"
            )
    if not 1 <= hold_ms <= g.DRIVE_HOLD_MS_MAX:
        raise DeviceError(
            f"{where}: DRIVE hold_ms must be in [1, {g.DRIVE_HOLD_MS_MAX}], got {hold_ms}"
        )


# The parameter definition for `name`, or a DeviceError listing the known names.
def param_spec(name: str) -> tuple:
    try:
        return PARAMS_BY_NAME[name]
    except KeyError:
        raise DeviceError(
            f"unknown parameter {name!r}; known: {', '.join(PARAMS_BY_NAME)}"
        ) from None


# Turn pipeline progress into (bytes acknowledged, total) callbacks.
def _progress_reporter(
    sizes: list[int], total: int, progress: Callable[[int, int], None] | None
) -> Callable[[list[Pending]], None] | None:
    if progress is None:
        return None
    last = [-1]

    def report(pendings: list[Pending]) -> None:
        done = sum(s for s, p in zip(sizes, pendings, strict=True) if p.done and p.error is None)
        if done != last[0]:
            last[0] = done
            progress(done, total)

    return report


# Raise the first refusal of a pipelined exchange (later ones follow from it).
def _raise_first_refusal(pendings: list[Pending], where: str) -> None:
    for p in pendings:
        if p.error is not None:
            raise NakError(p.msg, p.error, where)
        if p.cancelled:
            raise DeviceError(f"{where}: {p.msg.NAME} was not sent (an earlier request failed)")
