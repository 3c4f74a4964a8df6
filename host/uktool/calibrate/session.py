"""Device I/O of a calibration: back up the parameters, configure, run experiments, restore.

`CalibrationSession` is a context manager. Entering it reads every parameter (and writes them to
a backup file when asked, in `uktool config backup` format); leaving it, whatever happened
(an error, Ctrl-C), stops the motors and writes back every parameter that differs from the
backup, except those the user chose to keep (`--push`). Calibration replaces the stored table.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uktool.calibrate.experiment import FF_UNITY_Q16, Experiment, experiment_table
from uktool.device.backup import write_backup
from uktool.device.estop import estop_latched
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.trajectory.standstill import standstill_table
from uktool.wire import generated as g

# Raw parameter values during the runs: no feedback, ff = 1.0, no dead-band compensation, a
# telemetry frame every tick.
CALIBRATION_PARAMS = {
    "kp": 0,
    "ki": 0,
    "kx": 0,
    "ff_left": FF_UNITY_Q16,
    "ff_right": FF_UNITY_Q16,
    "deadband_left": 0,
    "deadband_right": 0,
    "telemetry_divider": 1,
    "following_error_max": 0,  # open loop: the position error is what the runs measure
}


@dataclass(frozen=True)
class Recording:
    """Telemetry of one run: 1-based run ticks and per wheel encoder position and PWM."""

    tick: np.ndarray
    counts: tuple[np.ndarray, np.ndarray]  # left, right
    pwm: tuple[np.ndarray, np.ndarray]
    outcome: str  # "completed", "stopped" or "fault: NAMES"


class CalibrationSession:
    """A device whose parameters are restored on exit; runs experiments and collects telemetry."""

    def __init__(self, dev: Device, backup_path: Path | None = None):
        self.dev = dev
        self.backup_path = backup_path
        self.saved: dict[str, int] = {}
        self.keep: set[str] = set()

    def __enter__(self) -> CalibrationSession:
        st = self.dev.status()
        if st.state in (g.State.RUNNING, g.State.STOPPING, g.State.DRIVING):
            raise DeviceError(f"{self.dev.port}: the robot is moving; stop it first")
        if st.state == g.State.FAULT:
            self.dev.clear_fault()
        self.saved = self.dev.params()
        if self.backup_path is not None:
            write_backup(self.dev, self.saved, self.backup_path)
        return self

    def __exit__(self, *exc: object) -> None:
        self.restore()

    # Motors off, then every parameter back to its saved value (except the kept ones).
    def restore(self) -> None:
        st = self.dev.status()
        if st.state in (g.State.RUNNING, g.State.STOPPING, g.State.DRIVING):
            self.dev.stop(wait=True)
        if st.state == g.State.FAULT and not estop_latched(st):
            self.dev.clear_fault()  # a latched ESTOP stays (parameters may be set in FAULT)
        for name, value in self.saved.items():
            if name not in self.keep and self.dev.param_get(name) != value:
                self.dev.param_set(name, value)

    # Set raw parameter values where they differ from the device's.
    def set_params(self, raw: dict[str, int]) -> None:
        for name, value in raw.items():
            if self.dev.param_get(name) != value:
                self.dev.param_set(name, value)

    # Write values the user keeps (they survive the restore).
    def push(self, raw: dict[str, int]) -> None:
        self.set_params(raw)
        self.keep |= set(raw)

    # Upload an experiment's table (making room first if needed) and run it to the end.
    def run(
        self, exp: Experiment, on_tick: Callable[[g.Telemetry], bool] | None = None
    ) -> Recording:
        info = self.dev.info
        assert info is not None
        cpr = self.dev.param_get("counts_per_rev")
        table = experiment_table(exp, info.control_period_us, cpr)
        if len(table) > self.dev.hello().table_capacity_bytes:
            self.dev.upload(standstill_table(info.control_period_us, cpr))
        crc = self.dev.upload(table).crc32
        limit_s = 10.0 + 3.0 * exp.ticks * info.control_period_us * 1e-6
        return collect(self.dev, crc, limit_s, on_tick)


# Run the stored table and gather its telemetry until STOPPED, a fault, or on_tick says stop
# (then STOP is sent and the ramp's frames are gathered too). Ctrl-C stops the motors.
def collect(
    dev: Device, crc: int, limit_s: float, on_tick: Callable[[g.Telemetry], bool] | None = None
) -> Recording:
    rows: list[g.Telemetry] = []
    link_timeout_ms = dev.param_get("link_timeout_ms")
    keepalive = link_timeout_ms / 3000 if link_timeout_ms else None
    deadline = time.monotonic() + limit_s
    outcome, stopping = "stopped", False
    dev.run(crc)
    try:
        for msg in dev.messages(keepalive_s=keepalive):
            if isinstance(msg, g.Telemetry):
                rows.append(msg)
                if on_tick is not None and not stopping and on_tick(msg):
                    dev.link.submit(g.Stop())
                    stopping = True
            elif isinstance(msg, g.Event):
                if msg.code == g.EventCode.STOPPED:
                    outcome = "stopped" if stopping else "completed"
                    break
                if msg.code == g.EventCode.FAULT_RAISED:
                    from uktool.device.run import fault_names

                    outcome = f"fault: {fault_names(msg.fault_bits)}"
                    break
            if time.monotonic() > deadline:
                raise DeviceError(
                    f"{dev.port}: no end of the calibration run after {limit_s:.0f} s"
                )
    except BaseException:
        dev.stop(wait=True)
        raise
    return _recording(rows, outcome)


# Arrays of a run's telemetry rows.
def _recording(rows: list[g.Telemetry], outcome: str) -> Recording:
    def col(name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in rows], dtype=np.int64)

    return Recording(
        col("tick"),
        (col("left_meas_counts"), col("right_meas_counts")),
        (col("left_pwm"), col("right_pwm")),
        outcome,
    )


# Run `exp` (a stand-still table) while `wait()` blocks in a thread (a person turning a wheel);
# print the counts through `show` about twice a second; returns the recording.
def run_while(
    session: CalibrationSession,
    exp: Experiment,
    wait: Callable[[], None],
    show: Callable[[int, int], None],
) -> Recording:
    done = threading.Event()
    last = [0.0]

    def waiter() -> None:
        try:
            wait()
        finally:
            done.set()

    thread = threading.Thread(target=waiter, daemon=True)
    thread.start()

    def on_tick(msg: g.Telemetry) -> bool:
        now = time.monotonic()
        if now - last[0] > 0.5:
            last[0] = now
            show(msg.left_meas_counts, msg.right_meas_counts)
        return done.is_set()

    return session.run(exp, on_tick)
