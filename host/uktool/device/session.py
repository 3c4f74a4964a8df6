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
from uktool.device.interrupt import InterruptGuard, StopRequested
from uktool.device.ports import BAUD, open_stream, resolve_port
from uktool.errors import DeviceError, EstopRequested, Interrupted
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
# After a Ctrl-C: the longest wait for the device to answer the abort or the commit (the link
# gives up sooner: `retries` back-offs from ~0.3 s, capped at rto_max_ms, are about 15 s)
INTERRUPT_WAIT_S = 20.0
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


# What a device found RECEIVING means and how to end it (every command that meets it says this).
def receiving_message(port: str) -> str:
    return (
        f"{port} is RECEIVING: an upload was left unfinished (interrupted, or another program "
        f"is uploading); `uktool upload --abort` ends it now, or the device drops it by itself "
        f"after {g.UPLOAD_IDLE_TIMEOUT_MS // 1000} s without upload frames, keeping its table"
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

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is EstopRequested:  # another uktool asked for an ESTOP (uktool.device.handover)
            with contextlib.suppress(Exception):
                self.estop()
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
            if exc.error == g.ErrorCode.ILLEGAL_STATE:
                self._refuse_if_receiving(msg, exc)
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

    # A request refused ILLEGAL_STATE because an unfinished upload holds the device: say so.
    def _refuse_if_receiving(self, msg: Any, exc: NakError) -> None:
        try:
            st = self.link.request(g.StatusGet(), timeout_s=5.0)
        except LinkError:
            return
        if st.state == g.State.RECEIVING:
            raise DeviceError(f"refused {msg.NAME}: {receiving_message(self.port)}") from exc

    # UPLOAD_ABORT: end an unfinished upload (a no-op unless RECEIVING); the STATUS before and
    # after it.
    def abort_upload(self) -> tuple[g.Status, g.Status]:
        before = self.status()
        self.request(g.UploadAbort())
        return before, self.status()

    # Upload a table: skip when the device already holds it (unless forced), else stream it
    # through the window, then check the device's STATUS names exactly this table.
    # With `make_room`, a table that fits only once the stored one is gone replaces it by the
    # smallest (stand-still) table first: then a failed upload leaves that, not the old table.
    # Ctrl-C is held back meanwhile (InterruptGuard): before UPLOAD_COMMIT is sent it aborts the
    # upload, after that it waits for the commit's answer; either way the device is not left
    # RECEIVING and Interrupted (exit 130) says which table it holds. `notice` shows the line
    # that answers a further Ctrl-C meanwhile (default: stderr).
    def upload(
        self,
        table: bytes,
        *,
        force: bool = False,
        make_room: bool = False,
        progress: Callable[[int, int], None] | None = None,
        notice: Callable[[str], None] | None = None,
    ) -> UploadResult:
        crc = table_crc32(table)
        with InterruptGuard(notice) as guard:
            before = self.status()
            if not force and before.table_crc32 == crc and before.table_len == len(table):
                if guard.requested:
                    raise Interrupted(f"interrupted: nothing sent, {self.port} {_holds(before)}")
                return UploadResult(len(table), crc, 0.0, True)
            result = self._upload_new(table, before, make_room, progress, guard)
            if guard.requested:  # after the commit was sent: it has been answered by now
                raise self._interrupted_after_commit(before, crc)
        return result

    # The upload proper (the device does not hold the table yet), under `guard`.
    def _upload_new(
        self,
        table: bytes,
        before: g.Status,
        make_room: bool,
        progress: Callable[[int, int], None] | None,
        guard: InterruptGuard,
    ) -> UploadResult:
        crc = table_crc32(table)
        if self._check_capacity(len(table), make_room):
            self._send_table(standstill_like(table), before, guard, None)
        retrans0 = self.link.stats.retransmits
        start = time.monotonic()
        self._send_table(table, before, guard, progress)
        seconds = time.monotonic() - start
        after = self.status()
        if after.table_crc32 != crc or after.table_len != len(table):
            raise DeviceError(
                f"{self.port}: upload not verified: device holds "
                f"{after.table_len} bytes CRC 0x{after.table_crc32:08X}, "
                f"sent {len(table)} bytes CRC 0x{crc:08X}"
            )
        return UploadResult(len(table), crc, seconds, False, self.link.stats.retransmits - retrans0)

    # UPLOAD_BEGIN, every UPLOAD_DATA and UPLOAD_COMMIT pipelined (spec §5: the commit costs no
    # round trip of its own), the commit put on the wire only once the data is and no Ctrl-C came
    # (so whether it was sent is one clear point): a Ctrl-C before that aborts the upload, one
    # after it waits for the commit's answer.
    def _send_table(
        self,
        table: bytes,
        before: g.Status,
        guard: InterruptGuard,
        progress: Callable[[int, int], None] | None,
    ) -> None:
        requests = upload_requests(table, self.info.max_frame_bytes if self.info else 64)
        sizes = [len(m.data) if isinstance(m, g.UploadData) else 0 for m in requests]
        report = _progress_reporter(sizes, len(table), progress)
        waiting = f"the commit was sent, waiting at most {INTERRUPT_WAIT_S:.0f} s for its answer"

        def on_progress(pendings: list[Pending]) -> None:
            if report is not None:
                report(pendings)
            if len(pendings) == len(requests):  # the commit is on the wire: its answer decides
                guard.waiting_for = waiting
                guard.answer_repeats()
            elif guard.requested:
                raise StopRequested

        try:
            try:
                if guard.requested:
                    raise StopRequested
                pendings = self.link.pipeline(
                    requests,
                    timeout_s=60.0 + len(table) * 0.01,
                    on_progress=on_progress,
                    hold_last=True,
                )
            except StopRequested:
                raise self._abort_interrupted(before, guard) from None
            _raise_first_refusal(pendings, self.port)
        except LinkError as exc:
            if self.restarted():
                raise self._reset_error("the upload", lambda: self._kept_table(before)) from None
            if isinstance(exc, NakError):
                self._raise_if_latched(exc)
            raise
        if self.restarted():
            raise self._reset_error("the upload", lambda: self._kept_table(before))

    # One request answered within INTERRUPT_WAIT_S, answering further Ctrl-Cs on stderr meanwhile.
    def _await(self, msg: Any, guard: InterruptGuard) -> None:
        p = self.link.submit(msg)

        def answered() -> bool:
            guard.answer_repeats()
            return p.done

        self.link.pump(answered, INTERRUPT_WAIT_S)
        if p.error is not None:
            raise NakError(msg, p.error, self.port)

    # Ctrl-C before the commit: drop what is not sent yet, UPLOAD_ABORT behind what is, wait for
    # its ACK; the Interrupted error to raise says which table the device holds.
    def _abort_interrupted(self, before: g.Status, guard: InterruptGuard) -> Interrupted:
        self.link.cancel_queued()
        guard.waiting_for = (
            f"aborting the upload, waiting at most {INTERRUPT_WAIT_S:.0f} s for {self.port} "
            "to confirm (so it is not left RECEIVING)"
        )
        try:
            self._await(g.UploadAbort(), guard)
            held = self.status()
        except DeviceError as exc:
            return Interrupted(
                f"interrupted: {self.port} did not confirm the abort of the upload ({exc}); it "
                f"drops the upload by itself after {g.UPLOAD_IDLE_TIMEOUT_MS // 1000} s without "
                f"one and keeps table 0x{before.table_crc32:08x}"
            )
        if (held.table_len, held.table_crc32) == (before.table_len, before.table_crc32):
            return Interrupted(f"interrupted: upload aborted, {self.port} still {_holds(held)}")
        return Interrupted(  # --replace had put the stand-still table in its place already
            f"interrupted: upload aborted, {self.port} {_holds(held)} (the stand-still table "
            f"--replace put in place of table 0x{before.table_crc32:08x})"
        )

    # Ctrl-C once the commit had been sent (and answered): which table the device holds now.
    def _interrupted_after_commit(self, before: g.Status, crc: int) -> Interrupted:
        held = self.status()
        if held.table_crc32 == crc:
            return Interrupted(
                f"interrupted after the commit was sent: {self.port} now {_holds(held, 'new ')}"
            )
        return Interrupted(f"interrupted after the commit was sent: {self.port} {_holds(held)}")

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
            f"capacity of {cap} bytes; `uktool compile --capacity {cap}` searches tolerance "
            "and travel window for settings that fit, or shorten the mission"
        )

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

    # Async messages (TELEMETRY, EVENT) as they arrive; PING every `keepalive_s` if set. Ends
    # when `until()` is true (checked every poll round, so also while nothing arrives).
    def messages(
        self,
        *,
        keepalive_s: float | None = None,
        poll_s: float = 0.01,
        until: Callable[[], bool] | None = None,
    ) -> Iterator[Any]:
        last_ping = last_msg = time.monotonic()
        running = False  # the last TELEMETRY said RUNNING or STOPPING
        while until is None or not until():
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


# "holds table 0x… (N bytes)" for a STATUS (`new `: "holds the new table …"), or "holds no table".
def _holds(st: g.Status, which: str = "") -> str:
    if not st.table_len:
        return "holds no table"
    the = f"the {which}" if which else ""
    return f"holds {the}table 0x{st.table_crc32:08x} ({st.table_len} bytes)"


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
        shown = zip(sizes[: len(pendings)], pendings, strict=True)  # the commit may be held back
        done = sum(s for s, p in shown if p.done and p.error is None)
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
