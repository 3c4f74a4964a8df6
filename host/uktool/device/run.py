"""Running the stored table: RUN per lap, telemetry collected into a run log, how the run ended.

Commands call these functions; all device I/O goes through uktool.device.session.Device.
"""

from __future__ import annotations

import datetime as dt
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from uktool.device.runlog import RunHeader, RunLogWriter
from uktool.device.session import Device
from uktool.device.upload import PreparedTable, apply_params, check_fits, prepare_mission
from uktool.mission.model import Mission
from uktool.planning.motion import Profile
from uktool.wire import generated as g


@dataclass
class RunOutcome:
    """How a run ended."""

    outcome: str  # "completed", "stopped", or "fault: NAMES"
    rows: int
    fault_bits: int = 0
    seconds: float = 0.0


# Run the stored table `header.laps` times back to back (one RUN per lap), logging every
# TELEMETRY row with its lap number; a lap that does not complete ends the run. Ctrl-C sends STOP
# and waits for the motors to be off. `stop_requested` (the live page's STOP button) is asked
# between frames: once it says yes, STOP is sent, the ramp is logged to its end, and the run's
# outcome is "stopped".
def run_table(
    dev: Device,
    header: RunHeader,
    log_path: Path | None,
    on_row: Callable[[dict], None] | None = None,
    on_event: Callable[[g.Event], None] | None = None,
    stop_requested: Callable[[], bool] | None = None,
) -> RunOutcome:
    link_timeout_ms = dev.param_get("link_timeout_ms")
    keepalive = link_timeout_ms / 3000 if link_timeout_ms else None
    writer = RunLogWriter(log_path, header) if log_path else None
    start = time.monotonic()
    result = RunOutcome("stopped", 0)
    try:
        for lap in range(1, max(header.laps, 1) + 1):
            if stop_requested and stop_requested():  # before this lap's RUN: nothing is sent
                result = RunOutcome("stopped", result.rows)
                break
            dev.run(header.table_crc32)
            done = _collect(dev, start, keepalive, writer, on_row, on_event, lap, stop_requested)
            result = RunOutcome(done.outcome, result.rows + done.rows, done.fault_bits)
            if done.outcome != "completed":
                break
    except KeyboardInterrupt:
        st = dev.stop(wait=True)
        result = RunOutcome("stopped by user", result.rows, st.fault_bits)
    finally:
        result.seconds = time.monotonic() - start
        if writer:
            writer.close(result.outcome)
    return result


# Read telemetry and events until this lap's run ends (STOPPED) or faults.
def _collect(
    dev: Device,
    start: float,
    keepalive: float | None,
    writer: RunLogWriter | None,
    on_row: Callable[[dict], None] | None,
    on_event: Callable[[g.Event], None] | None,
    lap: int = 1,
    stop_requested: Callable[[], bool] | None = None,
) -> RunOutcome:
    rows = 0
    stopping = False
    for msg in dev.messages(keepalive_s=keepalive):
        if stop_requested and not stopping and stop_requested():
            dev.stop(wait=False)  # the ramp's frames and its STOPPED event follow
            stopping = True
        if isinstance(msg, g.Telemetry):
            row = telemetry_row(msg, time.monotonic() - start, lap)
            rows += 1
            if writer:
                writer.write(row)
            if on_row:
                on_row(row)
        elif isinstance(msg, g.Event):
            if on_event:
                on_event(msg)
            if msg.code == g.EventCode.STOPPED:
                return RunOutcome("stopped" if stopping else "completed", rows)
            if msg.code == g.EventCode.FAULT_RAISED:
                return RunOutcome(f"fault: {fault_names(msg.fault_bits)}", rows, msg.fault_bits)
    raise AssertionError("unreachable: messages() never ends")


# One run-log row from a TELEMETRY message.
def telemetry_row(msg: g.Telemetry, host_time_s: float, lap: int = 1) -> dict:
    from dataclasses import asdict

    return {"host_time_s": host_time_s, "lap": lap, **asdict(msg)}


# Names of the set fault bits, e.g. "ESTOP|STALL_LEFT".
def fault_names(bits: int) -> str:
    # iterating a flag class yields its named members only: f.name is never None here
    return "|".join(f.name for f in g.Fault if bits & f and f.name is not None) or "none"


# The run-log header for a run of `prepared` (or of whatever the device holds): everything needed
# to trace a report back to the mission file, the table, the firmware, the parameters and the host.
def run_header(
    dev: Device,
    table_crc32: int,
    geometry: PreparedTable | None,
    mission: str | None,
    laps: int = 1,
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
        table_bytes=dev.status().table_len,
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
