"""The calibration steps in order, on an open device: direction, counts per revolution, sweep.

The person at the robot is reached through a `Ui` (the command line prompts; tests answer
for it). The result is a `Calibration` that document.py turns into a robot file.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uktool.calibrate import direction as dr
from uktool.calibrate.experiment import (
    DIRECTION_ON_TICKS,
    DIRECTION_PWM_FRACTION,
    Experiment,
    direction_experiment,
    still_experiment,
    sweep_experiment,
)
from uktool.calibrate.fit import FitError, FitResult, Level, fit_motor, position_at, step_tau
from uktool.calibrate.gains import Gains, feed_forward, suggest_gains
from uktool.calibrate.model import MotorModel, RealModel, to_real
from uktool.calibrate.session import CALIBRATION_PARAMS, CalibrationSession, Recording
from uktool.errors import DeviceError, UkError

WHEELS = ("left", "right")
TOP_PWM_FRACTION = 0.9  # the sweep's highest |PWM|, of full scale (and never above pwm_limit)
HOLD_TAUS = 4.0  # each sweep level lasts this many time constants (steady within 2 %)
HOLD_RANGE_TICKS = (15, 100)
STILL_TICKS = 12_000  # longest hand-turning run (2 minutes at 100 Hz)
CPR_AGREE = 0.02  # both wheels' measured counts per revolution must agree within 2 %
RMS_WARN_COUNTS = 2.0  # a fit worse than this does not describe the motor well


class CalibrationError(UkError):
    """Calibration could not go on (wiring, a wheel that does not turn, a bad measurement)."""


class Ui(Protocol):
    """What calibration needs from the person at the robot."""

    def say(self, text: str) -> None: ...  # print a line
    def turned_forward(self, wheel: str) -> bool: ...  # did that wheel turn forward?
    def wait_turns(self, wheel: str, turns: int) -> None: ...  # returns when the turns are done
    def show_counts(self, left: int, right: int) -> None: ...  # live counts while turning


@dataclass(frozen=True)
class Options:
    """Choices of a calibration run."""

    turns: int | None = None  # measure counts per revolution by hand-turning this many turns
    hold_ticks: int | None = None  # sweep level length; None: HOLD_TAUS time constants
    lam_ticks: float | None = None  # closed-loop time constant for the gains; None: the motor's


@dataclass(frozen=True)
class WheelCalibration:
    """One wheel: both directions' fits, the mean model, and the controller values from it."""

    wheel: str
    forward: FitResult
    backward: FitResult
    model: MotorModel
    real: RealModel
    ff: float  # PWM per (count/tick)
    deadband_pwm: int


@dataclass
class Calibration:
    """Everything calibration found."""

    period_us: int
    counts_per_rev: int
    counts_per_rev_measured: dict[str, int] | None
    polarity_before: int
    polarity: int
    directions: list[dr.WheelDirection]
    wheels: dict[str, WheelCalibration] = field(default_factory=dict)
    gains: Gains | None = None
    hold_ticks: int = 0

    # Controller parameters in real units (what a robot file's `controller:` section holds).
    def controller(self) -> dict[str, float]:
        assert self.gains is not None
        out: dict[str, float] = {"kp": self.gains.kp, "ki": self.gains.ki, "kx": self.gains.kx}
        for w in WHEELS:
            out[f"ff_{w}"] = self.wheels[w].ff
            out[f"deadband_{w}"] = self.wheels[w].deadband_pwm
        out["polarity"] = self.polarity
        return out


# Run the whole calibration inside an open session.
def calibrate(session: CalibrationSession, ui: Ui, opts: Options = Options()) -> Calibration:
    dev = session.dev
    assert dev.info is not None
    session.set_params(CALIBRATION_PARAMS)
    limit = dev.param_get("pwm_limit")
    top = min(limit, round(TOP_PWM_FRACTION * 1024))
    if top < 200:
        raise CalibrationError(
            f"pwm_limit is {limit}: the sweep needs at least 200 "
            f"(about 20 % duty); raise it with uktool config set pwm_limit"
        )
    polarity = dev.param_get("polarity")
    cal = Calibration(
        dev.info.control_period_us, dev.param_get("counts_per_rev"), None, polarity, polarity, []
    )
    tau_guess = _direction_step(session, ui, cal, round(DIRECTION_PWM_FRACTION * top))
    if opts.turns:
        _counts_per_rev(session, ui, cal, opts.turns)
    hold = opts.hold_ticks or int(np.clip(round(HOLD_TAUS * tau_guess), *HOLD_RANGE_TICKS))
    cal.hold_ticks = hold
    ui.say(f"sweep: {top} PWM down to 0 and back, both directions, {hold} ticks per level")
    _sweep(session, cal, top, hold)
    cal.gains = suggest_gains(cal.wheels["left"].model, cal.wheels["right"].model, opts.lam_ticks)
    for w in cal.wheels.values():
        rms = max(w.forward.rms_counts, w.backward.rms_counts)
        if rms > RMS_WARN_COUNTS:
            ui.say(
                f"warning: the {w.wheel} motor model misses the counts by {rms:.1f} counts "
                f"RMS per tick: look for backlash, a slipping wheel or a weak battery "
                f"(docs/calibration.md, troubleshooting)"
            )
    return cal


# Run an experiment and refuse a run that ended in a fault.
def _run(session: CalibrationSession, exp: Experiment) -> Recording:
    rec = session.run(exp)
    if rec.outcome.startswith("fault"):
        raise CalibrationError(
            f"{session.dev.port}: the calibration run ended with a "
            f"{rec.outcome}; is the robot on blocks with the wheels free?"
        )
    if len(rec.tick) < 0.9 * exp.ticks:
        raise CalibrationError(
            f"{session.dev.port}: only {len(rec.tick)} of {exp.ticks} telemetry frames arrived"
        )
    return rec


# Step 1: each motor alone; check directions, fix polarity, and estimate tau from the first step.
def _direction_step(session: CalibrationSession, ui: Ui, cal: Calibration, pwm: int) -> float:
    exp = direction_experiment(pwm)
    ui.say(
        f"direction: the left motor, then the right one, turn at PWM {pwm} for "
        f"{exp.parts[0][2] * cal.period_us / 2e6:.1f} s each"
    )
    rec = _run(session, exp)
    for i, (wheel, a, b) in enumerate(exp.parts):
        counts = _travel(rec, i, a, b)
        other = _travel(rec, 1 - i, a, b)
        try:
            w = dr.check_wheel(wheel, counts, other, ui.turned_forward(wheel), pwm)
        except dr.WiringError as exc:
            raise CalibrationError(str(exc)) from None
        cal.directions.append(w)
        ui.say("  " + dr.advice(w))
    cal.polarity = dr.fixed_polarity(cal.polarity_before, cal.directions)
    if cal.polarity != cal.polarity_before:
        ui.say(
            f"  polarity {cal.polarity_before} -> {cal.polarity} for the rest of the "
            f"calibration (saved only with --push)"
        )
        session.set_params({"polarity": cal.polarity})
    sign = 1 if cal.directions[0].counts > 0 else -1
    lv = Level(pwm, exp.parts[0][1], exp.parts[0][1] + DIRECTION_ON_TICKS)
    pos = position_at(rec.tick, sign * rec.counts[0], exp.ticks)
    try:
        return step_tau(pos, lv)
    except FitError:
        return 5.0


# Counts a wheel travelled from tick index a to b of the run (telemetry of run ticks a+1, b+1).
def _travel(rec: Recording, wheel: int, a: int, b: int) -> int:
    pos = np.interp([a + 1, b + 1], rec.tick, rec.counts[wheel])
    return round(float(pos[1] - pos[0]))


# Step 2 (optional): the person turns each wheel `turns` times by hand.
def _counts_per_rev(session: CalibrationSession, ui: Ui, cal: Calibration, turns: int) -> None:
    from uktool.calibrate.session import run_while

    measured = {}
    for i, wheel in enumerate(WHEELS):
        rec = run_while(
            session,
            still_experiment(STILL_TICKS),
            functools.partial(ui.wait_turns, wheel, turns),
            ui.show_counts,
        )
        counts = int(rec.counts[i][-1] - rec.counts[i][0]) if len(rec.tick) else 0
        measured[wheel] = counts_per_rev_from_turns(wheel, counts, turns, cal.counts_per_rev)
        ui.say(f"  {wheel}: {counts} counts in {turns} turns = {measured[wheel]} per revolution")
    cal.counts_per_rev_measured = measured
    cpr = agreed_counts_per_rev(measured)
    if cpr != cal.counts_per_rev:
        ui.say(f"  counts_per_rev {cal.counts_per_rev} -> {cpr} for the rest of the calibration")
        session.set_params({"counts_per_rev": cpr})
        cal.counts_per_rev = cpr


# Counts per revolution from a hand turn; refuses counts that cannot be a real measurement.
def counts_per_rev_from_turns(wheel: str, counts: int, turns: int, configured: int) -> int:
    if turns < 1:
        raise CalibrationError(f"turns must be at least 1, got {turns}")
    if abs(counts) < 4 * turns:
        raise CalibrationError(
            f"the {wheel} encoder counted {counts} while the wheel was to be "
            f"turned {turns} times by hand (configured {configured} per "
            f"revolution): was it turned, and is the encoder connected?"
        )
    if counts < 0:
        raise CalibrationError(
            f"the {wheel} encoder counted {counts} (backwards): turn the "
            f"wheel forward, the way that drives the robot ahead"
        )
    return round(counts / turns)


# The one counts_per_rev both wheels share; they must agree within CPR_AGREE.
def agreed_counts_per_rev(measured: dict[str, int]) -> int:
    lo, hi = min(measured.values()), max(measured.values())
    if hi - lo > CPR_AGREE * hi:
        raise CalibrationError(
            f"the wheels measured {measured['left']} and {measured['right']} "
            f"counts per revolution; the firmware has one value for both: "
            f"repeat the turns, or check the encoders and gearboxes"
        )
    return round((lo + hi) / 2)


# Step 3: the PWM sweep and its fits, per wheel and direction.
def _sweep(session: CalibrationSession, cal: Calibration, top: int, hold: int) -> None:
    exp = sweep_experiment(top, hold)
    rec = _run(session, exp)
    period_s = cal.period_us * 1e-6
    for i, wheel in enumerate(WHEELS):
        _check_applied(session.dev.port, wheel, exp, rec, i)
        fits = []
        for label, a, b in exp.parts:
            sign = 1 if label == "forward" else -1
            sel = (rec.tick >= a + 1) & (rec.tick <= b + 1)
            try:
                fits.append(
                    fit_motor(sign * exp.left[a:b], rec.tick[sel] - a, sign * rec.counts[i][sel])
                )
            except FitError as exc:
                raise CalibrationError(f"{wheel} wheel, {label}: {exc}") from None
        model = mean_model(fits[0].model, fits[1].model)
        ff, deadband = feed_forward(model)
        cal.wheels[wheel] = WheelCalibration(
            wheel,
            fits[0],
            fits[1],
            model,
            to_real(model, cal.counts_per_rev, period_s),
            ff,
            deadband,
        )


# Refuse a run whose applied PWM is not what the table commanded (another controller setting).
def _check_applied(port: str, wheel: str, exp: Experiment, rec: Recording, i: int) -> None:
    planned = (exp.left if i == 0 else exp.right)[np.clip(rec.tick - 1, 0, exp.ticks - 1)]
    inside = rec.tick <= exp.ticks
    bad = np.nonzero((planned != rec.pwm[i]) & inside)[0]
    if len(bad):
        k = bad[0]
        raise DeviceError(
            f"{port}: {wheel} PWM at tick {rec.tick[k]} was {rec.pwm[i][k]}, the "
            f"calibration table commanded {planned[k]}"
        )


# The mean of the two directions' models (the firmware has one ff and dead band per wheel).
def mean_model(a: MotorModel, b: MotorModel) -> MotorModel:
    return MotorModel(
        *(
            0.5 * (x + y)
            for x, y in zip(
                (a.gain, a.deadband_pwm, a.friction, a.tau_ticks),
                (b.gain, b.deadband_pwm, b.friction, b.tau_ticks),
                strict=True,
            )
        )
    )


# A short summary of a wheel for the terminal.
def summary(w: WheelCalibration) -> str:
    r = w.real
    return (
        f"{w.wheel}: gain {r.gain_radps_per_duty:.2f} rad/s per duty, dead band "
        f"{r.deadband_duty:.3f} duty, friction {r.friction_radps:.2f} rad/s, tau "
        f"{r.time_constant_s * 1000:.1f} ms -> ff {w.ff:.2f}, deadband {w.deadband_pwm} "
        f"(fit RMS {max(w.forward.rms_counts, w.backward.rms_counts):.2f} counts)"
    )
