"""Device I/O of `uktool check`: pulse each motor output, collect the counts, ask the person, fix.

Each output is pulsed alone with open-loop DRIVE PWM setpoints, forward and then back: the PWM
ramps up from START_PWM (ramp_values: steps of STEP_PWM or an eighth) every STEP_TICKS control
ticks until an encoder counts (that PWM is where the wheel starts), up to the cap; then it is held
RUN_EXTRA_PWM higher for RUN_TICKS so the counts show the direction, PWM 0 lets it coast to rest,
and STOP ends the pulse. Every DRIVE holds HOLD_MS only, so a
host that stops sending stops the wheels within that. Steps are counted in the device's
TELEMETRY ticks, so the check runs the same on a robot, on simavr and on the Python emulator at
any speed. The diagnosis itself is wiring.py's.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

from uktool.calibrate.wiring import (
    SIDES,
    Diagnosis,
    OutputTest,
    Pulse,
    Seen,
    diagnose,
    diagnosis_document,
    report_lines,
)
from uktool.device.backup import write_backup
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.wire import generated as g

START_PWM = 32  # first PWM of the ramp (3 % of full scale): below any motor's start
STEP_PWM = 16  # smallest ramp step (1.6 % of full scale)
STEP_SHARE = 8  # ramp steps are at least 1/8 of the PWM: the start figure within 12.5 %
STEP_TICKS = 8  # control ticks per ramp step (80 ms: a wheel just past its start makes a count)
CAP_PWM = 640  # the ramp's top (62.5 %): above the large-dead-band threshold, below stall_pwm
RUN_EXTRA_PWM = 96  # held this far above the start to show the direction clearly
RUN_TICKS = 20  # ticks at that PWM (0.2 s: a hundred counts and more, and a turn one can see)
REFRESH_TICKS = 8  # a held setpoint is sent again after this many ticks
# Each DRIVE's hold: the wheels stop this soon if the host goes quiet. The DRIVE is sent every
# REFRESH_TICKS (80 ms); gaps measured over a check: at most 99 ms on `emu://` in real time,
# 282 ms at realtime=0 (its clock runs ~20 ticks ahead while the host reads), and a host stalled
# by a loaded machine once let 500 ms pass on simavr.
HOLD_MS = 1000
REST_TICKS = 10  # a wheel whose counts have not changed for this many ticks is at rest
COAST_TICKS = 150  # the longest the check waits for a wheel to coast to rest
STALE_FRAMES_MAX = 100  # frames of an older command after which a new one counts as applied


class CheckUi(Protocol):
    """The person at the robot."""

    def say(self, text: str) -> None:
        """Show a line."""

    def saw(self, output: str) -> Seen:
        """Which wheel turned, and which way first, while the output was pulsed."""

    def confirm_fix(self, before: int, after: int) -> bool:
        """Whether to write the new polarity value."""


@dataclass(frozen=True)
class CheckResult:
    """What `uktool check` found, and what it changed."""

    diagnosis: Diagnosis
    tests: dict[str, OutputTest]
    cap_pwm: int = CAP_PWM  # the ramp's top this check used
    fixed: bool = False  # the polarity fix was written
    recheck: Diagnosis | None = None  # the check after the fix
    backup_path: str | None = None

    @property
    def ok(self) -> bool:
        """True when the wiring is right (after the fix, if one was written)."""
        return (self.recheck or self.diagnosis).ok


# Refuse to move a device that is running or in FAULT, saying how to clear it.
def check_state(dev: Device) -> g.Status:
    st = dev.status()
    state = g.State(st.state)
    if state in (g.State.RUNNING, g.State.STOPPING, g.State.DRIVING, g.State.RECEIVING):
        raise DeviceError(
            f"{dev.port}: the device is {state.name}: nothing moved; end it with `uktool stop` "
            f"and run the check again"
        )
    if state == g.State.FAULT:
        bits = [str(f.name) for f in g.Fault if st.fault_bits & f]
        raise DeviceError(
            f"{dev.port}: the device is in FAULT ({', '.join(bits) or 'no bits'}): nothing moved; "
            f"clear it with `uktool estop --clear` and run the check again"
        )
    if dev.param_get("telemetry_divider") == 0:
        raise DeviceError(
            f"{dev.port}: telemetry_divider is 0 (no TELEMETRY): nothing moved; "
            f"`uktool config set telemetry_divider 1` first"
        )
    if st.fault_bits & g.Fault.PARAMS_CORRUPT:
        raise DeviceError(
            f"{dev.port}: the stored parameters were corrupt at boot (defaults loaded): nothing "
            f"moved; write them first (`uktool config restore` or `uktool config set`)"
        )
    return st


class _PulseRecorder:
    """Counts of both encoder inputs over one pulse, from TELEMETRY."""

    def __init__(self, messages: Iterator[Any]) -> None:
        self.messages = messages  # the device's async messages, one stream for the whole pulse
        self.low = [0, 0]
        self.high = [0, 0]
        self.last = [0, 0]
        self.tick = 0
        self.start_pwm: int | None = None  # the command in the frame where a count first showed

    # Take one TELEMETRY frame of a pulse of `output`; the first count sets the start PWM.
    def take(self, t: g.Telemetry, output: str) -> None:
        self.tick = t.tick
        self.last = [t.left_meas_counts, t.right_meas_counts]
        if self.start_pwm is None and self.last != [0, 0]:
            self.start_pwm = abs(getattr(t, f"{output}_pwm"))
        self.low = [min(a, b) for a, b in zip(self.low, self.last, strict=True)]
        self.high = [max(a, b) for a, b in zip(self.high, self.last, strict=True)]

    @property
    def moved(self) -> bool:
        """True once either input has counted."""
        return self.start_pwm is not None


class WiringCheck:
    """The pulses of one check on one device."""

    def __init__(self, dev: Device, ui: CheckUi, cap_pwm: int = CAP_PWM) -> None:
        self.dev, self.ui = dev, ui
        self.cap_pwm = cap_pwm

    # Drive one output at `pwm` (signed) for `ticks` TELEMETRY ticks that show that command (or
    # until the wheel moves, when `stop_on_move`), the DRIVE sent again every REFRESH_TICKS.
    def _hold(self, rec: _PulseRecorder, output: str, pwm: int, ticks: int, stop_on_move: bool):
        done = 0
        while done < ticks and not (stop_on_move and rec.moved):
            done += self._drive_for(
                rec, output, pwm, min(REFRESH_TICKS, ticks - done), stop_on_move
            )

    # One DRIVE, then TELEMETRY until `ticks` frames show its command (or the wheel moves); frames
    # still on their way from the command before count for the encoders, not for the ticks.
    # Returns the ticks done.
    def _drive_for(
        self, rec: _PulseRecorder, output: str, pwm: int, ticks: int, stop_on_move: bool
    ) -> int:
        left, right = (pwm, 0) if output == "left" else (0, pwm)
        self.dev.drive(g.DriveMode.PWM, left, right, HOLD_MS)
        fresh = stale = 0
        for msg in rec.messages:
            if isinstance(msg, g.Event) and msg.code == g.EventCode.FAULT_RAISED:
                raise DeviceError(_fault_text(self.dev.port, msg.detail))
            if not isinstance(msg, g.Telemetry):
                continue
            rec.take(msg, output)
            if msg.state != g.State.DRIVING:
                raise DeviceError(
                    f"{self.dev.port}: the device ended the pulse itself (DRIVE_TIMEOUT: the "
                    f"host did not send the next setpoint within {HOLD_MS} ms); run it again"
                )
            if getattr(msg, f"{output}_pwm") == pwm:
                fresh += 1
            else:
                stale += 1
            if (stop_on_move and rec.moved) or fresh >= ticks:
                return fresh
            if stale >= STALE_FRAMES_MAX:  # the frames never show it: take it as applied
                return ticks
        return fresh  # pragma: no cover (messages() does not end)

    # One pulse of one output in one direction: the ramp, the hold, PWM 0 until the wheel is at
    # rest (so the next pulse starts from rest), STOP.
    def pulse(self, output: str, sign: int) -> Pulse:
        rec = _PulseRecorder(self.dev.messages())
        try:
            for pwm in ramp_values(self.cap_pwm):
                self._hold(rec, output, sign * pwm, STEP_TICKS, True)
                if rec.moved:
                    break
            run = 0
            if rec.start_pwm is not None:
                run = min(self.cap_pwm, rec.start_pwm + RUN_EXTRA_PWM)
                self._hold(rec, output, sign * run, RUN_TICKS, False)
                self._coast(rec, output)
        finally:
            self.dev.stop()
            self.dev.link.take_async()  # the pulse's last frames, all sent before STOP's reply
        net = (rec.last[0], rec.last[1])
        span = (rec.high[0] - rec.low[0], rec.high[1] - rec.low[1])
        return Pulse(output, sign, rec.start_pwm, run, net, span)

    # PWM 0 until neither count has changed for REST_TICKS ticks (at most COAST_TICKS).
    def _coast(self, rec: _PulseRecorder, output: str) -> None:
        for _ in range(COAST_TICKS // REST_TICKS):
            before = list(rec.last)
            self._hold(rec, output, 0, REST_TICKS, False)
            if rec.last == before:
                return

    # Both pulses of one output and what the person saw.
    def output_test(self, output: str) -> OutputTest:
        self.ui.say(f"pulsing the {output} motor output: forward, then back")
        forward = self.pulse(output, 1)
        back = (
            self.pulse(output, -1) if forward.start_pwm is not None else replace(forward, sign=-1)
        )
        return OutputTest(output, forward, back, self.ui.saw(output))

    # Every output's test and the diagnosis.
    def run(self) -> tuple[dict[str, OutputTest], Diagnosis]:
        polarity = self.dev.param_get("polarity")
        tests = {o: self.output_test(o) for o in SIDES}
        board = g.Board(self.dev.info.board).name if self.dev.info else "UNO"
        driver = _name_of(g.PARAM_VALUES["driver"], self.dev.param_get("driver"))
        return tests, diagnose(tests, polarity, str(board), driver)


# The name of a parameter's raw value (the number itself when it has none).
def _name_of(values: dict[str, int], raw: int) -> str:
    return next((name for name, v in values.items() if v == raw), str(raw))


# The message for a fault the device raised during a pulse.
def _fault_text(port: str, bits: int) -> str:
    names = [str(f.name) for f in g.Fault if bits & f]
    return (
        f"{port}: the device raised {', '.join(names)} during the check and stopped the motors; "
        f"clear it with `uktool estop --clear` (wheels off the ground and free?)"
    )


# The PWM values of the ramp up to `cap_pwm` (included): steps of STEP_PWM, or an eighth of the
# PWM once that is larger, so a motor that starts late is found in a third fewer steps.
def ramp_values(cap_pwm: int) -> list[int]:
    values = [START_PWM]
    while values[-1] < cap_pwm:
        values.append(min(cap_pwm, values[-1] + max(STEP_PWM, values[-1] // STEP_SHARE)))
    return [v for v in values if v <= cap_pwm]


# The ramp's top: `cap_pwm`, within pwm_limit and one step below stall_pwm while stall detection
# is on (a wheel that turns without counting must not fault the device).
def ramp_cap(dev: Device, cap_pwm: int = CAP_PWM) -> int:
    cap = min(cap_pwm, dev.param_get("pwm_limit"))
    if dev.param_get("stall_time_ms") > 0:
        cap = min(cap, dev.param_get("stall_pwm") - STEP_PWM)
    return cap


# The whole check: refuse a moving or faulted device, pulse, diagnose and report; with consent
# back up the parameters, write the polarity fix and check again.
def check_wiring(
    dev: Device, ui: CheckUi, backup_path: Path, cap_pwm: int = CAP_PWM
) -> CheckResult:
    check_state(dev)
    check = WiringCheck(dev, ui, ramp_cap(dev, cap_pwm))
    tests, diagnosis = check.run()
    for line in report_lines(diagnosis, tests):
        ui.say(line)
    after = diagnosis.polarity_after
    if after is None or after == diagnosis.polarity_before or not diagnosis.findings:
        return CheckResult(diagnosis, tests, check.cap_pwm)
    if not ui.confirm_fix(diagnosis.polarity_before, after):
        return CheckResult(diagnosis, tests, check.cap_pwm)
    write_backup(dev, dev.params(), backup_path)
    ui.say(f"parameters backed up to {backup_path}")
    dev.param_set("polarity", after)
    ui.say(f"polarity {diagnosis.polarity_before} -> {after} written; checking again")
    retests, recheck = check.run()
    for line in report_lines(recheck, retests):
        ui.say(line)
    return CheckResult(diagnosis, tests, check.cap_pwm, True, recheck, str(backup_path))


# The result as one JSON-ready document (`uktool check --json`).
def result_document(result: CheckResult) -> dict[str, object]:
    doc: dict[str, object] = {
        "ok": result.ok,
        **diagnosis_document(result.diagnosis, result.tests),
        "cap_pwm": result.cap_pwm,
        "fixed": result.fixed,
        "backup": result.backup_path,
    }
    if result.recheck is not None:
        doc["recheck"] = diagnosis_document(result.recheck, {})
    return doc
