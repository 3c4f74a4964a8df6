"""`uktool upload MISSION.yaml|TABLE.ukt`: plan, compile, upload, verify and commit a table;
`uktool upload --abort`: end an upload left unfinished (the device RECEIVING)."""

from __future__ import annotations

import json
import sys

import click

from uktool.commands._device_opts import device_options


@click.command("upload")
@click.argument("source", type=click.Path(dir_okay=False), required=False)
@device_options
@click.option("--force", is_flag=True, help="Upload even if the device already holds this table.")
@click.option(
    "--replace",
    is_flag=True,
    help="If the table fits only without the stored one, first swap the stored table "
    "for a stand-still table (a failed upload then leaves that one).",
)
@click.option(
    "--tolerance-mm-s",
    "tolerance_mmps",
    type=click.FloatRange(min=0, min_open=True),
    help="Compile with this wheel-speed tolerance in mm/s (missions only; the mission's "
    "table.tolerance is in m/s: 0.001 = 1 mm/s).",
)
@click.option(
    "--abort",
    is_flag=True,
    help="Instead of uploading, end an upload left unfinished (device RECEIVING); the stored "
    "table stays.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def command(
    source: str | None,
    port: str | None,
    baud: int,
    force: bool,
    replace: bool,
    tolerance_mmps: float | None,
    abort: bool,
    as_json: bool,
) -> None:
    """Upload a mission (planned and compiled first) or a .ukt table to the device. Ctrl-C before
    the commit aborts the upload (the stored table stays); after it, waits for the answer."""
    from uktool.device.estop import preflight
    from uktool.device.session import Device
    from uktool.device.upload import apply_params, check_fits, prepare_table
    from uktool.errors import UsageError
    from uktool.wire.params import SPECS

    if abort or source is None:
        if source is not None or not abort:
            raise UsageError("give a MISSION.yaml or TABLE.ukt to upload, or --abort alone")
        return _abort(port, baud, as_json)
    prepared = prepare_table(source, tolerance_mmps)  # every input check before any I/O
    with Device.open(port, baud=baud) as dev:
        preflight(dev, "UPLOAD")
        check_fits(prepared, dev, tolerance_mmps)
        if prepared.note and not as_json:  # said once the table is known to fit
            click.echo(prepared.note, err=True)
        bar = None if as_json else _ProgressBar(len(prepared.data))
        changed = apply_params(dev, prepared.device_params)  # counts_per_rev checked at commit
        try:
            result = dev.upload(
                prepared.data,
                force=force,
                make_room=replace,
                progress=bar,
                notice=bar.interject if bar else None,
            )
        finally:
            if bar:
                bar.finish()  # end the bar's line, so an error starts on a line of its own
    out = {
        "port": dev.port,
        "size_bytes": result.size_bytes,
        "crc32": f"0x{result.crc32:08x}",
        "skipped": result.skipped,
        "seconds": round(result.seconds, 4),
        "bytes_per_s": round(result.bytes_per_s, 1),
        "retransmits": result.retransmits,
        "params_set": {name: SPECS[name].as_json(v) for name, v in changed.items()},
    }
    if as_json:
        click.echo(json.dumps(out))
    elif result.skipped:
        click.echo(
            f"{dev.port} already holds this table ({result.size_bytes} bytes, CRC "
            f"{out['crc32']}): nothing sent (use --force to upload anyway)"
        )
    else:
        click.echo(
            f"uploaded {result.size_bytes} bytes to {dev.port} in {result.seconds:.2f} s "
            f"({result.bytes_per_s:.0f} B/s), verified and committed, CRC {out['crc32']}"
        )
    for name, value in changed.items():
        if not as_json:
            click.echo(f"set {name} = {SPECS[name].describe_with_raw(value)}")


# `upload --abort`: UPLOAD_ABORT, and what the device was doing and holds.
def _abort(port: str | None, baud: int, as_json: bool) -> None:
    from uktool.device.session import Device
    from uktool.wire import generated as g

    with Device.open(port, baud=baud) as dev:
        before, after = dev.abort_upload()
    was = g.State(before.state).name
    held = (
        f"table 0x{after.table_crc32:08x} ({after.table_len} bytes)"
        if after.table_len
        else "no table"
    )
    if as_json:
        click.echo(
            json.dumps(
                {
                    "port": dev.port,
                    "was": was,
                    "state": g.State(after.state).name,
                    "crc32": f"0x{after.table_crc32:08x}",
                    "size_bytes": after.table_len,
                }
            )
        )
    elif before.state == g.State.RECEIVING:
        click.echo(
            f"upload aborted: {dev.port} was RECEIVING, it is "
            f"{g.State(after.state).name} and holds {held}"
        )
    else:
        click.echo(f"nothing to abort: {dev.port} is {was} and holds {held}")


class _ProgressBar:
    """A one-line progress bar with bytes/s on stderr."""

    def __init__(self, total: int):
        import time

        self.total, self.start, self.clock = total, time.monotonic(), time.monotonic
        self.shown = False

    # Redraw the bar for `done` of `total` bytes acknowledged.
    def __call__(self, done: int, total: int) -> None:
        if not sys.stderr.isatty() and done not in (0, total):
            return
        width = 30
        filled = width * done // max(total, 1)
        rate = done / max(self.clock() - self.start, 1e-6)
        sys.stderr.write(
            f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} B {rate:6.0f} B/s"
        )
        sys.stderr.flush()
        self.shown = True

    # A line of its own below the bar (which redraws on the line after it).
    def interject(self, text: str) -> None:
        sys.stderr.write(("\n" if self.shown else "") + text + "\n")
        sys.stderr.flush()
        self.shown = False  # until it is drawn again

    # End the bar's line.
    def finish(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
