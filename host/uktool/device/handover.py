"""`uktool stop` and `uktool estop` while another uktool holds the port (a `run` in another
terminal): the port is exclusive, so they ask that process to act instead, then confirm on the
device themselves once it has let go.

stop sends the holder SIGINT, its Ctrl-C (STOP, the ramp logged, the motors off, exit 130);
estop sends SIGUSR1, on which uktool's command line raises EstopRequested in the main thread and
the open Device sends ESTOP on its way out. A holder that does not let go of the port in time is
killed for an ESTOP (the ESTOP is then sent by the asking process); for a STOP it is reported.
Only a process whose command is uktool is signalled.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from typing import Any

from uktool.errors import DeviceError, PortBusyError
from uktool.holders import Holder, alive

STOP_SIGNAL = signal.SIGINT  # the holder's Ctrl-C
ESTOP_SIGNAL = getattr(signal, "SIGUSR1", None)  # the holder sends ESTOP (POSIX only)
STOP_WAIT_S = 10.0  # a STOP ramp ends within 1 s; the holder then writes its log and exits
ESTOP_WAIT_S = 2.0  # before a holder that has not let go is killed
Say = Callable[[str], None]  # where the one line about the holder goes


# The uktool process named by a busy port's error, or None when it is not one (or is this one).
def uktool_holder(exc: PortBusyError) -> Holder | None:
    holder = exc.holder
    if not isinstance(holder, Holder) or holder.pid == os.getpid():
        return None
    return holder if holder.command.split(" ", 1)[0] == "uktool" else None


# Signal `holder` and wait up to `wait_s` for it to exit; False when it is still running.
def signal_and_wait(holder: Holder, sig: int, wait_s: float) -> bool:
    try:
        os.kill(holder.pid, sig)
    except ProcessLookupError:
        return True
    except PermissionError:
        raise DeviceError(
            f"{holder.label()} holds the port and is not ours to signal: stop it there (Ctrl-C)"
        ) from None
    deadline = time.monotonic() + wait_s
    while alive(holder.pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    return not alive(holder.pid)


# Open the device to stop it (`estop`: to ESTOP it); a uktool holding the port is asked to act
# first, and `say` gets one line about it. Returns the open Device.
def open_taking_over(open_device: Callable[[], Any], estop: bool, say: Say) -> Any:
    try:
        return open_device()
    except PortBusyError as exc:
        holder = uktool_holder(exc)
        if holder is None or (estop and ESTOP_SIGNAL is None):
            raise
        if estop:
            _ask_for_estop(holder, say)
        elif signal_and_wait(holder, STOP_SIGNAL, STOP_WAIT_S):
            say(f"{holder.label()} held the port: sent it Ctrl-C, it stopped the robot and exited")
        else:
            raise DeviceError(
                f"{exc}: sent it Ctrl-C (SIGINT) and it has not exited after "
                f"{STOP_WAIT_S:.0f} s; `uktool estop` cuts the motors"
            ) from None
    return _open_when_free(open_device)


# SIGUSR1 to `holder` (it sends ESTOP and exits); killed when it has not let go in time.
def _ask_for_estop(holder: Holder, say: Say) -> None:
    assert ESTOP_SIGNAL is not None
    if signal_and_wait(holder, ESTOP_SIGNAL, ESTOP_WAIT_S):
        say(f"{holder.label()} held the port: it sent ESTOP and exited")
    else:
        signal_and_wait(holder, signal.SIGKILL, ESTOP_WAIT_S)
        say(f"{holder.label()} held the port and did not let go: killed it")


# Open once the port has been let go (a socket emulator may take a moment to see the close).
def _open_when_free(open_device: Callable[[], Any]) -> Any:
    deadline = time.monotonic() + 2.0
    while True:
        try:
            return open_device()
        except PortBusyError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)
