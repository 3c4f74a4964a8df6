"""The teleop loop: keys in, DRIVE out at REFRESH_S with a hold_ms (HOLD_MS), STOP when the dead-man
lapses, telemetry into the status block; whatever ends it, the robot is stopped before it returns.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from uktool.device.run import fault_names
from uktool.device.session import Device, params_corrupt_message
from uktool.errors import DeviceError
from uktool.teleop.control import Geometry, Motion, Pose, Teleop, WheelRates, advance, wheel_rates
from uktool.teleop.keys import Key, KeyDecoder
from uktool.teleop.screen import HELP, View, redraw, status_lines
from uktool.wire import generated as g
from uktool.wire.link import NakError

REFRESH_S = 0.05  # DRIVE is re-sent at 20 Hz while a key holds...
HOLD_MS = 300  # ...and each holds 300 ms on the device: six refreshes may be lost
SCREEN_S = 0.1  # the status block is redrawn at 10 Hz
POLL_S = 0.01  # the link is read this long between key reads
DRIVE_STATES = (g.State.IDLE, g.State.READY, g.State.DRIVING)  # where a DRIVE is taken


class Screen(Protocol):
    """Where keys come from and the status goes (the terminal, or a test's double)."""

    def read(self, timeout_s: float) -> bytes: ...
    def write(self, text: str) -> None: ...
    def suspend(self) -> None: ...
    def shield(self) -> None: ...


@dataclass
class Streamer:
    """Sends the setpoints: DRIVE while the command moves, one STOP when it stops moving."""

    dev: Device
    hold_ms: int = HOLD_MS
    driving: bool = False  # a DRIVE was accepted and no STOP sent since
    note: str = ""

    # Send what `rates` asks for now; `state` is the device's latest known state.
    def send(self, rates: WheelRates, still: bool, state: int) -> None:
        if still:
            if self.driving:
                self.dev.stop(wait=False)
                self.driving = False
            return
        if state not in DRIVE_STATES:
            return  # still ramping down (STOPPING) or in FAULT: DRIVE would be refused
        try:
            self.dev.drive(g.DriveMode.RATE, rates.left_q16, rates.right_q16, self.hold_ms)
        except NakError as exc:
            if exc.error != g.ErrorCode.ILLEGAL_STATE:  # (that one: the STOP ramp still runs)
                self.note = f"DRIVE refused: {g.ErrorCode(exc.error).name}"
            return
        self.driving = True


# Refuse to drive a device in FAULT or on corrupt parameters, before any DRIVE; its STATUS.
def check_ready(dev: Device) -> g.Status:
    st = dev.status()
    if st.fault_bits & g.Fault.PARAMS_CORRUPT:
        raise DeviceError(params_corrupt_message(dev.port))
    if st.state not in DRIVE_STATES:
        raise DeviceError(
            f"{dev.port} is {g.State(st.state).name} (faults {fault_names(st.fault_bits)}); "
            "clear it with `uktool estop --clear` or stop it with `uktool stop` first"
        )
    return st


class Session:
    """One teleop session on an open device."""

    def __init__(
        self,
        dev: Device,
        geom: Geometry,
        top_speed_mps: float,
        screen: Screen,
        hold_ms: int = HOLD_MS,
        state: int = g.State.IDLE,
    ):
        self.dev, self.geom, self.screen = dev, geom, screen
        self.teleop = Teleop(top_speed_mps, geom.track_width_m)
        self.streamer = Streamer(dev, hold_ms)
        self.final: g.Status | None = None  # the device's STATUS after the closing stop
        self.decoder = KeyDecoder()
        self.telemetry: g.Telemetry | None = None
        self.state = state  # the device's, from STATUS, then from each TELEMETRY and EVENT
        self.pose = Pose()
        self.faults = "none"
        self.lines = 0  # lines of the last status block drawn

    # Drive until q/Ctrl-C; the robot is stopped when this returns or raises.
    def run(self, clock: Callable[[], float] = time.monotonic) -> g.Status:
        self.screen.write(f"{HELP}\ngeometry: {self.geom.source}\n")
        try:
            self._loop(clock)
        finally:
            self.screen.shield()
            self.final = self.dev.stop(wait=True)
        return self.final

    # The loop proper: returns on a quit key.
    def _loop(self, clock: Callable[[], float]) -> None:
        next_send = next_draw = clock()
        while True:
            for key, level in self.decoder.feed(self.screen.read(0)):
                if not self._key(key, level, clock()):
                    return
            now = clock()
            if now >= next_send:
                self._send(now)
                next_send = now + REFRESH_S
            self._take_messages()
            if now >= next_draw:
                self._draw(now)
                next_draw = now + SCREEN_S

    # Handle one key; False to quit.
    def _key(self, key: Key, level: int, now: float) -> bool:
        self.teleop = self.teleop.press(key, now, level)
        if key is Key.QUIT:
            return False
        if key is Key.STOP:
            self._send(now)
        if key is Key.SUSPEND:
            self.dev.stop(wait=True)
            self.streamer.driving = False
            self.screen.write("\nsuspended with the robot stopped; `fg` to drive again\n")
            self.screen.suspend()
            self.lines = 0
        return True

    # Stream the command of `now` (DRIVE, or STOP when it lapsed).
    def _send(self, now: float) -> None:
        motion = self.teleop.motion(now)
        self.streamer.send(self._rates(motion), motion.still, self.state)

    # The wheel rates of a motion.
    def _rates(self, motion: Motion) -> WheelRates:
        return wheel_rates(motion, self.geom)

    # Read the link: telemetry moves the pose; events become the note.
    def _take_messages(self) -> None:
        for msg in self.dev.take_messages(POLL_S):
            if isinstance(msg, g.Telemetry):
                self.telemetry, self.state = msg, msg.state
                self.pose = advance(
                    self.pose, msg.left_meas_counts, msg.right_meas_counts, msg.tick, self.geom
                )
            elif isinstance(msg, g.Event):
                self.faults, self.state = fault_names(msg.fault_bits), msg.state
                self.streamer.note = f"event {g.EventCode(msg.code).name}"

    # Redraw the status block.
    def _draw(self, now: float) -> None:
        view = View(
            self.teleop,
            self._rates(self.teleop.motion(now)),
            self.telemetry,
            self.state,
            self.pose,
            self.faults,
            self.streamer.note,
        )
        lines = status_lines(view, self.geom)
        self.screen.write(redraw(lines, self.lines))
        self.lines = len(lines)
