"""Running the stored table: RUN per lap, telemetry collected into a run log, how the run ended.

Commands call these functions; all device I/O goes through uktool.device.session.Device.
"""

from __future__ import annotations

import datetime as dt
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from uktool.device.interrupt import InterruptGuard
from uktool.device.runlog import RunHeader, RunLogWriter
from uktool.device.session import MOVING_STATES, STOP_WALL_S, Device, params_corrupt_message
from uktool.device.stream import StreamFeeder, StreamStats, begin_stream, error_name
from uktool.device.upload import PreparedTable, apply_params, check_fits, prepare_mission
from uktool.errors import DeviceError, EstopRequested
from uktool.mission.model import Mission
from uktool.planning.motion import Profile
from uktool.wire import generated as g

STOPPED_BY_USER = "stopped by the user"  # RunOutcome.outcome after a Ctrl-C


@dataclass
class RunOutcome:
    """How a run ended."""

    outcome: str  # "completed", "stopped", STOPPED_BY_USER, "fault: NAMES", or "refused: ..."
    rows: int
    fault_bits: int = 0
    seconds: float = 0.0
    stream: StreamStats | None = None  # a streamed run's feeding figures

    @property
    def interrupted(self) -> bool:
        """True when the person stopped the run (Ctrl-C)."""
        return self.outcome == STOPPED_BY_USER


@dataclass
class _Recorder:
    """Where a run's async messages go: the log, the caller's callbacks, and the row count."""

    writer: RunLogWriter | None
    on_row: Callable[[dict], None] | None
    on_event: Callable[[g.Event], None] | None
    start: float
    rows: int = 0
    tick: int | None = None  # the latest TELEMETRY's run tick
    feeder: StreamFeeder | None = None  # a streamed run's (its EVENTs go there too)

    # Log one TELEMETRY or pass on one EVENT; returns how the lap ended if this message ends it.
    def take(self, msg: object, lap: int) -> tuple[str, int] | None:
        if isinstance(msg, g.Telemetry):
            row = telemetry_row(msg, time.monotonic() - self.start, lap)
            self.rows += 1
            self.tick = msg.tick
            if self.writer:
                self.writer.write(row)
            if self.on_row:
                self.on_row(row)
        elif isinstance(msg, g.Event):
            if self.on_event:
                self.on_event(msg)
            if self.feeder is not None:
                self.feeder.on_event(msg)
            if msg.code == g.EventCode.STOPPED:
                if self.feeder is not None and self.feeder.error is not None:
                    return f"refused: {error_name(self.feeder.error)}", 0
                return "completed", 0
            if msg.code == g.EventCode.FAULT_RAISED:
                return f"fault: {fault_names(msg.fault_bits)}", msg.fault_bits
        return None


# Run the stored table `header.laps` times back to back (one RUN per lap), logging every
# TELEMETRY row with its lap number; a lap that does not complete ends the run. Ctrl-C sends STOP
# and keeps logging until the motors are off (the ramp to standstill is in the log).
# `stop_requested` (the live page's STOP button) is asked between frames like a Ctrl-C:
# STOP is sent, the ramp is logged to its end, and the run's outcome is "stopped".
# `stream`: run these table bytes instead, streamed as they run (STREAM_BEGIN, one lap; the
# stored table stays untouched); the log and the outcomes are those of a stored table's run.
def run_table(
    dev: Device,
    header: RunHeader,
    log_path: Path | None,
    on_row: Callable[[dict], None] | None = None,
    on_event: Callable[[g.Event], None] | None = None,
    stop_requested: Callable[[], bool] | None = None,
    stream: bytes | None = None,
) -> RunOutcome:
    link_timeout_ms = dev.param_get("link_timeout_ms")
    keepalive = link_timeout_ms / 3000 if link_timeout_ms else None
    if stream is not None and dev.status().fault_bits & g.Fault.PARAMS_CORRUPT:
        raise DeviceError(params_corrupt_message(dev.port))
    writer = RunLogWriter(log_path, header) if log_path else None
    rec = _Recorder(writer, on_row, on_event, time.monotonic())
    outcome, bits, lap = "stopped", 0, 1
    try:
        with InterruptGuard() as guard:
            # A Ctrl-C or the page's STOP button.
            def stop() -> bool:
                return guard.requested > 0 or bool(stop_requested and stop_requested())

            for lap in range(1, max(header.laps, 1) + 1):
                if stop():  # before this lap's RUN: no RUN is sent
                    break
                if stream is not None:
                    rec.feeder = begin_stream(dev, stream)
                else:
                    dev.run(header.table_crc32)
                outcome, bits = _collect(dev, rec, keepalive, lap, stop)
                if outcome != "completed" or stream is not None:
                    break
            if rec.feeder is not None:
                rec.feeder.close()
            if stop() and not outcome.startswith(("fault", "refused")):
                outcome, bits = stop_by_user(dev, rec, lap, guard)
                if outcome == STOPPED_BY_USER and not guard.requested:
                    outcome = "stopped"  # the page's STOP button, not a Ctrl-C
    except EstopRequested:
        outcome = "ESTOP asked for by `uktool estop`"
        raise
    finally:
        stats = rec.feeder.stats if rec.feeder is not None else None
        result = RunOutcome(outcome, rec.rows, bits, time.monotonic() - rec.start, stats)
        if writer:
            writer.close(result.outcome)
    return result


# Read telemetry and events until this lap's run ends (STOPPED) or faults, or `stop()` is true
# (then the outcome is "stopped", and the device still runs).
def _collect(
    dev: Device,
    rec: _Recorder,
    keepalive: float | None,
    lap: int,
    stop: Callable[[], bool],
) -> tuple[str, int]:
    feeder = rec.feeder

    # Between messages: a streamed run's next chunk; a stream refused before anything moved ends
    # the lap here (the device is back in READY or IDLE and sends nothing more).
    def until() -> bool:
        if feeder is not None:
            feeder.pump(rec.tick)
            if feeder.error is not None and rec.tick is None:
                return True
        return stop()

    for msg in dev.messages(keepalive_s=keepalive, until=until):  # `until`: no message is lost
        ended = rec.take(msg, lap)
        if ended is not None:
            return ended
    if feeder is not None and feeder.error is not None and rec.tick is None:
        return f"refused: {error_name(feeder.error)}", 0
    return "stopped", 0


# After a Ctrl-C: STOP, then keep logging until the device reports the motors off (EVENT STOPPED
# or a fault) or STATUS says they are, within STOP_WALL_S; past that ESTOP, as Device.stop does.
# Further Ctrl-Cs are ignored meanwhile, with a line on stderr.
def stop_by_user(dev: Device, rec: _Recorder, lap: int, guard: InterruptGuard) -> tuple[str, int]:
    guard.waiting_for = (
        f"stopping the robot, logging the STOP ramp until its motors are off "
        f"(at most {STOP_WALL_S:.0f} s)"
    )
    dev.request(g.Stop())
    deadline = time.monotonic() + STOP_WALL_S
    while time.monotonic() < deadline:
        guard.answer_repeats()
        msgs = dev.take_messages(0.05)
        for msg in msgs:
            ended = rec.take(msg, lap)
            if ended is not None:
                return (STOPPED_BY_USER, 0) if ended[0] == "completed" else ended
        if not any(isinstance(m, g.Telemetry) for m in msgs):
            st = dev.status()  # nothing running (the Ctrl-C came between laps) or silent
            if st.state not in MOVING_STATES:
                for msg in dev.take_messages(0.02):
                    rec.take(msg, lap)
                if st.state == g.State.FAULT:  # its EVENT FAULT_RAISED was lost
                    return f"fault: {fault_names(st.fault_bits)}", st.fault_bits
                return STOPPED_BY_USER, 0
    st = dev.estop()
    late = f" (no standstill {STOP_WALL_S:.0f} s after STOP: sent ESTOP)"
    return f"fault: {fault_names(st.fault_bits)}{late}", st.fault_bits


# One run-log row from a TELEMETRY message (its fields are ints: a shallow copy, as asdict's deep
# one was a fifth of a streamed run's host time on the twin).
def telemetry_row(msg: g.Telemetry, host_time_s: float, lap: int = 1) -> dict:
    return {"host_time_s": host_time_s, "lap": lap, **vars(msg)}


# Names of the set fault bits, e.g. "ESTOP|STALL_LEFT".
def fault_names(bits: int) -> str:
    # iterating a flag class yields its named members only: f.name is never None here
    return "|".join(f.name for f in g.Fault if bits & f and f.name is not None) or "none"


# The run-log header for a run of `prepared` (or of whatever the device holds): everything needed
# to trace a report back to the mission file, the table, the firmware, the parameters and the host.
# `table_bytes`: the size of the table run (a streamed one's; default the stored table's).
def run_header(
    dev: Device,
    table_crc32: int,
    geometry: PreparedTable | None,
    mission: str | None,
    laps: int = 1,
    table_bytes: int | None = None,
) -> RunHeader:
    import platform

    from uktool import __version__

    info = dev.info
    fw = (
        (
            f"{info.fw_major}.{info.fw_minor}.{info.fw_patch} build {info.build_id:08x} "
            f"board {g.Board(info.board).name}"
        )
        if info
        else None
    )
    params = dev.params()
    period = info.control_period_us if info else 10_000
    radius, track = (geometry.wheel_radius_m, geometry.track_width_m) if geometry else (0.0, 0.0)
    # the hash of the bytes the table was prepared from (read once): re-reading the file here
    # would name whatever it holds now, not the mission that was checked against the device
    sha = geometry.source_sha256 if geometry is not None and mission else None
    return RunHeader(
        period,
        params["counts_per_rev"],
        radius,
        track,
        table_crc32,
        mission=mission,
        firmware=fw,
        port=dev.port,
        started_utc=dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        params=params,
        laps=laps,
        table_bytes=dev.status().table_len if table_bytes is None else table_bytes,
        mission_sha256=sha,
        uktool_version=__version__,
        host=platform.node(),
        wheel_radius_left_m=geometry.wheel_radius_left_m if geometry else 0.0,
        wheel_radius_right_m=geometry.wheel_radius_right_m if geometry else 0.0,
    )


# Upload a planned mission to `port` and run it to the end with a log at `log_path` (the device
# part of `uktool demo`); returns how the run ended.
def fly(
    m: Mission,
    mission_path: str,
    profile: Profile,
    port: str,
    log_path: Path,
    echo: Callable[[str], None] = print,
) -> RunOutcome:
    prepared = prepare_mission(m, mission_path, profile)
    with Device.open(port) as dev:
        check_fits(prepared, dev, None)
        apply_params(dev, prepared.device_params)  # counts_per_rev must match at commit
        up = dev.upload(prepared.data)
        echo(
            f"table: {len(prepared.data)} bytes, CRC 0x{up.crc32:08x}"
            + (" (already on the device)" if up.skipped else f", uploaded in {up.seconds:.2f} s")
        )
        header = run_header(dev, up.crc32, prepared, mission_path)
        outcome = run_table(dev, header, log_path)
    echo(f"run {outcome.outcome}: {outcome.rows} telemetry frames")
    return outcome
