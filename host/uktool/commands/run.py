"""`uktool run`: count down, run the stored table (N laps), show live tracking, log telemetry,
stop on Ctrl-C."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from uktool.commands._device_opts import device_options


@click.command("run")
@device_options
@click.option(
    "--log",
    "log_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write every telemetry frame to this CSV run log.",
)
@click.option(
    "--mission",
    "mission_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The mission the table came from (recorded in the log with its geometry).",
)
@click.option(
    "--laps",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Run the stored table this many times back to back (one RUN per lap).",
)
@click.option(
    "--countdown",
    "countdown_s",
    type=click.FloatRange(min=0),
    help="Seconds to count down before the robot moves (Ctrl-C cancels, nothing is "
    "sent); default 3 on a serial port, 0 on emulators and sockets.",
)
@click.option(
    "--stream",
    "stream_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Run this mission (.yaml) or table (.ukt) without storing it: it is compiled as "
    "upload would (no capacity limit) and its bytes stream to the device while it runs, "
    "so it may be larger than the device holds. The stored table stays.",
)
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary at the end.")
@click.option(
    "--live",
    "live_page",
    is_flag=True,
    help="Follow the run on a local web page (needs --mission): planned and odometry paths, "
    "wheel rates, PWM, lap progress, faults, and a STOP button.",
)
@click.option(
    "--no-browser",
    is_flag=True,
    help="With --live: print the page's address, do not open a browser "
    "(also $UKTOOL_NO_BROWSER=1).",
)
def command(
    port: str | None,
    baud: int,
    log_path: Path | None,
    mission_path: Path | None,
    laps: int,
    countdown_s: float | None,
    stream_path: Path | None,
    as_json: bool,
    live_page: bool,
    no_browser: bool,
) -> None:
    """Run the table stored on the device until it ends (or stream one: --stream); Ctrl-C stops
    the robot safely."""
    from uktool.device.estop import preflight
    from uktool.device.run import fault_names, run_header, run_table
    from uktool.device.session import Device, receiving_message, resets_on_open
    from uktool.device.upload import apply_params, prepare_table
    from uktool.errors import DeviceError, Interrupted, UsageError
    from uktool.wire import generated as g

    if live_page and mission_path is None and stream_path is None:
        raise UsageError("--live needs --mission FILE: the page draws its planned path")
    streamed = _streamed(stream_path, mission_path, laps)
    if streamed is not None and streamed.mission is not None:
        mission_path = stream_path  # the mission the log names, for `uktool report --mission`
    geometry = streamed or (prepare_table(mission_path) if mission_path else None)
    with Device.open(port, baud=baud) as dev:
        preflight(dev, "STREAM_BEGIN" if streamed else "RUN")
        st = dev.status()
        if st.state == g.State.RECEIVING:  # before the countdown and the log: RUN is refused
            raise DeviceError(f"cannot run: {receiving_message(dev.port)}")
        if streamed is not None:
            from uktool.device.stream import check_streamable

            check_streamable(streamed, dev)
            apply_params(dev, streamed.device_params)  # counts_per_rev, the mission's gains
            crc = streamed.crc32
        else:
            if st.table_len == 0:
                raise DeviceError(
                    f"{dev.port} holds no table: run `uktool upload MISSION.yaml` first"
                )
            if geometry is not None and geometry.crc32 != st.table_crc32:
                raise DeviceError(
                    f"{dev.port} holds table 0x{st.table_crc32:08x}, not the one "
                    f"{mission_path} compiles to (0x{geometry.crc32:08x}): upload it"
                )
            crc = st.table_crc32
        header = run_header(
            dev,
            crc,
            geometry,
            str(mission_path) if mission_path else None,
            laps,
            len(streamed.data) if streamed is not None else None,
        )
        wait = countdown_s if countdown_s is not None else 3.0 if resets_on_open(dev.port) else 0
        live = None if as_json else _LiveLine(header)
        data = streamed.data if streamed is not None else None
        if live_page and geometry is not None:
            result = _run_with_page(dev, header, log_path, geometry, wait, live, no_browser, data)
        else:
            countdown(wait)
            result = run_table(dev, header, log_path, on_row=live, stream=data)
    if live:
        live.finish()
    summary = {
        "outcome": result.outcome,
        "laps": laps,
        "telemetry_rows": result.rows,
        "seconds": round(result.seconds, 3),
        "log": str(log_path) if log_path else None,
    }
    if result.stream is not None:
        s = result.stream
        summary["stream"] = {
            "table_bytes": s.bytes_total,
            "table_crc32": f"0x{crc:08x}",
            "chunks_taken": s.chunks_taken,
            "chunks_refused": s.chunks_refused,
            "queue_lowest_bytes": s.lowest_fill,
            "underrun": s.underrun,
        }
    if as_json:
        click.echo(json.dumps(summary))
    else:
        what = (
            f"streamed {result.stream.bytes_total} bytes (table 0x{crc:08x}), "
            if result.stream is not None
            else ""
        )
        click.echo(
            f"run {result.outcome}: {what}{laps} lap{'s' * (laps > 1)}, {result.rows} telemetry "
            f"frames in {result.seconds:.1f} s" + (f", log {log_path}" if log_path else "")
        )
    if result.outcome.startswith("refused"):
        raise DeviceError(f"{dev.port} {result.outcome.replace('refused', 'refused the stream')}")
    if result.fault_bits:
        raise DeviceError(f"device fault: {fault_names(result.fault_bits)}")
    if result.interrupted:
        raise Interrupted(
            "interrupted: STOP sent, the robot ramped to standstill and its motors are off"
        )
    if live_page and result.outcome == "stopped":
        from uktool.live.view import StoppedFromPage

        raise StoppedFromPage()


# The table `run --stream PATH` streams, compiled (or read) before any port is opened, or None
# without --stream. One lap: a mission's laps are compiled into its table.
def _streamed(stream_path, mission_path, laps):
    from uktool.device.upload import prepare_table
    from uktool.errors import UsageError

    if stream_path is None:
        return None
    if laps != 1:
        raise UsageError(
            "--laps with --stream: a streamed table runs once; set `laps:` in the mission"
        )
    streamed = prepare_table(stream_path)  # no capacity: the device need not hold it
    if mission_path is not None:
        named = prepare_table(mission_path)
        if named.crc32 != streamed.crc32:
            raise UsageError(
                f"--mission {mission_path} compiles to table 0x{named.crc32:08x}, not the "
                f"streamed {stream_path} (0x{streamed.crc32:08x})"
            )
    return streamed


# `run --live`: the same run with the page beside it (uktool.live), its address on stderr.
def _run_with_page(dev, header, log_path, geometry, wait_s, line, no_browser, stream=None):
    import functools

    from uktool.live.view import PageOptions, browser_wanted, run_live

    page = PageOptions(geometry.data, geometry.profile, geometry.source, browser_wanted(no_browser))
    echo = functools.partial(click.echo, err=True)
    return run_live(dev, header, log_path, page, lambda: countdown(wait_s), line, echo, stream)


# Count down on stderr before the robot moves; Ctrl-C here cancels with nothing sent.
def countdown(seconds: float) -> None:
    import math
    import time

    end = time.monotonic() + seconds
    try:
        while (left := end - time.monotonic()) > 1e-3:
            whole = math.ceil(left - 1e-3)
            click.echo(f"\rstarting in {whole} s (Ctrl-C cancels) ", err=True, nl=False)
            time.sleep(left - (whole - 1))  # until the shown number is due to change
    except KeyboardInterrupt:
        click.echo("\ncountdown cancelled: nothing was sent to the robot", err=True)
        raise click.exceptions.Abort() from None
    if seconds > 0:
        click.echo("\rgo                               ", err=True)


class _LiveLine:
    """Redraws one status line: time, reference vs measured wheel speed, PWM."""

    def __init__(self, header):
        import math

        self.period_s = header.period_us * 1e-6
        scale = 2 * math.pi * header.wheel_radius_m / header.counts_per_rev
        self.mps = scale / self.period_s / 65536.0 if header.wheel_radius_m else None
        self.last_tick = -(10**9)

    # Show a row at most 10 times per second of robot time.
    def __call__(self, row: dict) -> None:
        if 0 <= row["tick"] - self.last_tick < 0.1 / self.period_s:
            return  # (ticks start again in every lap: a smaller tick is a new lap)
        self.last_tick = row["tick"]
        parts = [f"lap {row.get('lap', 1)} t={(row['tick'] + 1) * self.period_s:6.2f}s"]
        for side in ("left", "right"):
            ref, meas = row[f"{side}_ref_rate_q16"], row[f"{side}_meas_rate_q16"]
            if self.mps:
                parts.append(f"{side} {ref * self.mps:+.3f}/{meas * self.mps:+.3f} m/s")
            else:
                parts.append(f"{side} {ref / 65536:+.2f}/{meas / 65536:+.2f} c/tick")
            parts.append(f"pwm {100 * row[f'{side}_pwm'] / 1024:+5.1f}%")
        line = "  ".join(parts)
        if sys.stderr.isatty():
            sys.stderr.write("\r" + line)
            sys.stderr.flush()

    # End the live line.
    def finish(self) -> None:
        if sys.stderr.isatty():
            sys.stderr.write("\n")
