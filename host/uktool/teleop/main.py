"""`uktool drive` as a function: check the input, open the device, drive from the terminal."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from uktool.device.session import Device
from uktool.errors import UsageError
from uktool.teleop.loop import HOLD_MS, Session, check_ready
from uktool.teleop.robotfile import geometry_for, load_geometry
from uktool.teleop.terminal import Leave, driving_terminal
from uktool.wire import generated as g


@dataclass(frozen=True)
class DriveRequest:
    """What the command line asked for."""

    port: str | None
    baud: int
    robot_path: Path | None
    top_speed_mps: float | None  # level 9's speed; None: 0.3 m/s or the robot's max_wheel_speed
    hold_ms: int = HOLD_MS  # how long each DRIVE holds on the device (its own failsafe)


# Drive the robot from the terminal on `fd_in`/`out`; the closing line. Nothing is sent unless
# the input is a terminal and the robot file is good; the robot is stopped however this ends
# (a SIGTERM/SIGHUP/SIGINT arrives as terminal.Leave, after the stop).
def drive(req: DriveRequest, fd_in: int, out: TextIO) -> str:
    if not os.isatty(fd_in):
        raise UsageError(
            "uktool drive reads keys from a terminal, and stdin is not one (run it in a terminal)"
        )
    numbers = load_geometry(req.robot_path)
    top = req.top_speed_mps or numbers.top_speed_mps
    with Device.open(req.port, baud=req.baud) as dev:
        st = check_ready(dev)
        assert dev.info is not None  # Device.open handshakes
        geom = geometry_for(numbers, dev.param_get("counts_per_rev"), dev.info.control_period_us)
        with driving_terminal(fd_in, out) as term:
            session = Session(dev, geom, top, term, req.hold_ms, st.state)
            try:
                final = session.run()
            except Leave as exc:
                if session.final is not None:
                    exc.state = g.State(session.final.state).name
                raise
    return f"{dev.port}: stopped, state {g.State(final.state).name}"
