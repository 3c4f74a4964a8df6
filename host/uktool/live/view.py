"""`uktool run --live`: the run loop of uktool.device.run with the live page beside it.

The page is served from 127.0.0.1 while the countdown and the run go on; rows and events reach
it as they arrive, its STOP button makes the run loop send STOP, and when the run has ended the
page is given the outcome before the server closes (it then shows the view as disconnected).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from uktool.device.run import RunOutcome, run_table
from uktool.device.runlog import RunHeader
from uktool.device.session import Device
from uktool.errors import DeviceError, UkError
from uktool.live.model import LiveRun
from uktool.live.planned import planned_path, start_of
from uktool.live.server import LiveServer

NO_BROWSER_ENV = "UKTOOL_NO_BROWSER"  # set (to anything but "" or "0"): print the URL only


class StoppedFromPage(UkError):
    """The person pressed STOP on the live page (exit status 130, as for Ctrl-C)."""

    exit_code = 130

    def __init__(self) -> None:
        super().__init__("stopped from the live page (STOP): the robot is stopped")


@dataclass(frozen=True)
class PageOptions:
    """What the live page shows and where it is opened."""

    table_bytes: bytes  # the table the device holds, replayed for the planned path
    profile: object | None  # the mission's plan (its start pose), None for a .ukt
    mission: str  # the file given with --mission
    open_browser: bool = True
    port: int = 0  # 0: a free port


# Serve the page, call `before_run` (the countdown), run the table with the page's hooks, and
# hand the page the outcome; `echo` prints the page's address. `stream`: the table bytes of a
# streamed run (run_table's).
def run_live(
    dev: Device,
    header: RunHeader,
    log_path: Path | None,
    page: PageOptions,
    before_run: Callable[[], None],
    on_row: Callable[[dict], None] | None,
    echo: Callable[[str], None],
    stream: bytes | None = None,
) -> RunOutcome:
    if header.params.get("telemetry_divider") == 0:
        raise DeviceError(
            f"{dev.port}: telemetry_divider is 0, so the live page would get no telemetry: "
            "`uktool config set telemetry_divider 1`"
        )
    plan = planned_path(page.table_bytes, header, start_of(page.profile))
    live = LiveRun(header, plan, page.mission)
    server = LiveServer(live, page.port).start()
    echo(f"live view: {server.url} (its STOP button stops the robot)")
    if page.open_browser:
        _open_browser(server.url, echo)
    try:
        before_run()
        result = run_table(
            dev,
            header,
            log_path,
            on_row=_both(on_row, live.add_row),
            on_event=live.add_event,
            stop_requested=live.stop_requested,
            stream=stream,
        )
    except BaseException as exc:  # the page shows why the run did not end normally
        live.finish(f"ended: {str(exc) or 'cancelled'}", len(live.samples), 0.0)
        raise
    finally:
        if live.end is None:
            live.finish(result.outcome, result.rows, result.seconds, result.fault_bits)
        server.close()
    return result


# True unless --no-browser or $UKTOOL_NO_BROWSER says not to open one.
def browser_wanted(no_browser_flag: bool) -> bool:
    return not no_browser_flag and os.environ.get(NO_BROWSER_ENV, "") in ("", "0")


# Open the page in the desktop's browser; without a desktop (no DISPLAY on Linux: it would be a
# text browser taking over this terminal) say to open the address by hand.
def _open_browser(url: str, echo: Callable[[str], None]) -> None:
    import webbrowser

    desktop = sys.platform in ("darwin", "win32") or any(
        os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY")
    )
    if not desktop or not webbrowser.open(url):
        echo("live view: no desktop browser to open here: open the address above yourself")


# Call both row hooks (the terminal's line, the page).
def _both(
    first: Callable[[dict], None] | None, second: Callable[[dict], None]
) -> Callable[[dict], None]:
    if first is None:
        return second

    def call(row: dict) -> None:
        first(row)
        second(row)

    return call
