"""The device workflow behind `upload` and `run`: prepare a table, upload it, run it, log it.

Commands call these functions; all device I/O goes through uktool.protocol.device.Device.
"""

from __future__ import annotations

import datetime as dt
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from uktool.errors import DeviceError
from uktool.protocol import generated as g
from uktool.protocol.crc import table_crc32
from uktool.protocol.device import Device
from uktool.runlog import RunHeader, RunLogWriter
from uktool.trajectory.standstill import MIN_TABLE_BYTES


@dataclass(frozen=True)
class PreparedTable:
    """A checked table ready to upload, and where it came from."""

    data: bytes
    source: str  # the file given on the command line
    mission: object | None  # the Mission when compiled from one
    period_us: int
    counts_per_rev: int
    wheel_radius_m: float
    track_width_m: float
    device_params: dict[str, int]  # raw parameter values to set before running

    @property
    def crc32(self) -> int:
        """CRC-32 of the table (what the device reports once it holds it)."""
        return table_crc32(self.data)


# Read a .ukt or plan and compile a mission into a table; nothing touches a device here.
def prepare_table(path: str | Path, tolerance_mmps: float | None = None,
                  capacity_bytes: int | None = None) -> PreparedTable:
    path = Path(path)
    if path.suffix == ".ukt":
        from uktool.trajectory.files import read_table_file

        table, data = read_table_file(path)
        h = table.header
        return PreparedTable(data, str(path), None, h.period_us, h.counts_per_rev,
                             h.wheel_radius_um * 1e-6, h.track_width_um * 1e-6, {})
    from uktool.mission import load_mission

    return prepare_mission(load_mission(path), str(path), None, tolerance_mmps, capacity_bytes)


# Compile a loaded mission (planning it unless its profile is given) into a table to upload.
def prepare_mission(m, path: str, profile=None, tolerance_mmps: float | None = None,
                    capacity_bytes: int | None = None) -> PreparedTable:
    from uktool.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile, period_us_for

    params = device_params(m.controller, m.source)
    tolerance_mps = tolerance_mmps / 1000 if tolerance_mmps else m.table.tolerance_mps
    period_us = period_us_for(m.control.rate_hz, m.source)
    options = CompileOptions(period_us=period_us, tolerance_mps=tolerance_mps,
                             capacity_bytes=capacity_bytes, source=m.source)
    result = compile_profile(profile if profile is not None else plan(m), options)
    r = m.robot
    params.setdefault("counts_per_rev", r.counts_per_rev)
    return PreparedTable(result.data, path, m, period_us, r.counts_per_rev,
                         r.wheel_radius_m, r.track_width_m, params)


# Mission `controller:` values (real units) as raw device parameter values, range-checked.
def device_params(controller: dict[str, float], source: str) -> dict[str, int]:
    from uktool.params import controller_to_raw

    return controller_to_raw(controller, source)


# Check a prepared table against what the device says it can take, before sending anything.
def check_fits(prepared: PreparedTable, dev: Device, tolerance_mmps: float | None) -> None:
    info = dev.info
    if info is None:
        return
    if prepared.period_us != info.control_period_us:
        raise DeviceError(f"{prepared.source}: table is for a {prepared.period_us} µs control "
                          f"period, {dev.port} runs at {info.control_period_us} µs; set "
                          f"control.rate to {1e6 / info.control_period_us:g} Hz and recompile")
    if prepared.mission is None:  # a .ukt: its encoder resolution must be the device's
        device_cpr = dev.param_get("counts_per_rev")
        if prepared.counts_per_rev != device_cpr:
            raise DeviceError(f"{prepared.source}: table is compiled for {prepared.counts_per_rev}"
                              f" counts/rev, {dev.port} is set to {device_cpr}; recompile it, or "
                              f"`uktool config set counts_per_rev {prepared.counts_per_rev}`")
    stored = dev.status().table_len
    # the most the device takes: beside the stored table, or in its place (upload --replace)
    most = info.table_capacity_bytes + max(stored - MIN_TABLE_BYTES, 0)
    if len(prepared.data) > most:
        if prepared.mission is not None:  # recompile against the capacity for the hint
            prepare_table(prepared.source, tolerance_mmps, most)
        raise DeviceError(f"{prepared.source}: table of {len(prepared.data)} bytes exceeds "
                          f"{dev.port}'s capacity of {most} bytes")


# Set the parameters a table needs (encoder resolution, mission gains) where they differ.
def apply_params(dev: Device, params: dict[str, int]) -> dict[str, int]:
    changed = {}
    for name, value in params.items():
        if dev.param_get(name) != value:
            changed[name] = dev.param_set(name, value)
    return changed


@dataclass
class RunOutcome:
    """How a run ended."""

    outcome: str  # "completed", "stopped", or "fault: NAMES"
    rows: int
    fault_bits: int = 0
    seconds: float = 0.0


# Run the stored table `header.laps` times back to back (one RUN per lap), logging every
# TELEMETRY row with its lap number; a lap that does not complete ends the run. Ctrl-C sends STOP
# and waits for the motors to be off.
def run_table(dev: Device, header: RunHeader, log_path: Path | None,
              on_row: Callable[[dict], None] | None = None,
              on_event: Callable[[g.Event], None] | None = None) -> RunOutcome:
    link_timeout_ms = dev.param_get("link_timeout_ms")
    keepalive = link_timeout_ms / 3000 if link_timeout_ms else None
    writer = RunLogWriter(log_path, header) if log_path else None
    start = time.monotonic()
    result = RunOutcome("stopped", 0)
    try:
        for lap in range(1, max(header.laps, 1) + 1):
            dev.run(header.table_crc32)
            done = _collect(dev, start, keepalive, writer, on_row, on_event, lap)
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
def _collect(dev: Device, start: float, keepalive: float | None, writer: RunLogWriter | None,
             on_row: Callable[[dict], None] | None,
             on_event: Callable[[g.Event], None] | None, lap: int = 1) -> RunOutcome:
    rows = 0
    for msg in dev.messages(keepalive_s=keepalive):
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
                return RunOutcome("completed", rows)
            if msg.code == g.EventCode.FAULT_RAISED:
                return RunOutcome(f"fault: {fault_names(msg.fault_bits)}", rows, msg.fault_bits)
    raise AssertionError("unreachable: messages() never ends")


# One run-log row from a TELEMETRY message.
def telemetry_row(msg: g.Telemetry, host_time_s: float, lap: int = 1) -> dict:
    from dataclasses import asdict

    return {"host_time_s": host_time_s, "lap": lap, **asdict(msg)}


# Names of the set fault bits, e.g. "ESTOP|STALL_LEFT".
def fault_names(bits: int) -> str:
    return "|".join(f.name for f in g.Fault if bits & f) or "none"


# The run-log header for a run of `prepared` (or of whatever the device holds): everything needed
# to trace a report back to the mission file, the table, the firmware, the parameters and the host.
def run_header(dev: Device, table_crc32: int, geometry: PreparedTable | None,
               mission: str | None, laps: int = 1) -> RunHeader:
    import hashlib
    import platform

    from uktool import __version__

    info = dev.info
    fw = (f"{info.fw_major}.{info.fw_minor}.{info.fw_patch} build {info.build_id:08x} "
          f"board {g.Board(info.board).name}") if info else None
    params = dev.params()
    period = info.control_period_us if info else 10_000
    radius, track = ((geometry.wheel_radius_m, geometry.track_width_m) if geometry
                     else (0.0, 0.0))
    sha = None
    if mission and Path(mission).is_file():
        sha = hashlib.sha256(Path(mission).read_bytes()).hexdigest()
    return RunHeader(period, params["counts_per_rev"], radius, track, table_crc32,
                     mission=mission, firmware=fw, port=dev.port,
                     started_utc=dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
                     params=params, laps=laps, table_bytes=dev.status().table_len,
                     mission_sha256=sha, uktool_version=__version__, host=platform.node())


# Upload a planned mission to `port`, run it to the end with a log, and report it against the
# plan: the whole field workflow in one call (used by `uktool demo`).
def fly(m, mission_path: str, profile, port: str, out_dir: Path,
        echo: Callable[[str], None] = print):
    from uktool.report_html import build_field_report, write_field_report
    from uktool.runlog import read_runlog

    prepared = prepare_mission(m, mission_path, profile)
    log_path = out_dir / "run.csv"
    with Device.open(port) as dev:
        check_fits(prepared, dev, None)
        apply_params(dev, prepared.device_params)  # counts_per_rev must match at commit
        up = dev.upload(prepared.data)
        echo(f"table: {len(prepared.data)} bytes, CRC 0x{up.crc32:08x}"
             + (" (already on the device)" if up.skipped else f", uploaded in {up.seconds:.2f} s"))
        header = run_header(dev, up.crc32, prepared, mission_path)
        outcome = run_table(dev, header, log_path)
    echo(f"run {outcome.outcome}: {outcome.rows} telemetry frames")
    field = build_field_report(read_runlog(log_path), profile, mission_path, m.name)
    return field.laps[0], [log_path, *write_field_report(field, out_dir)]
