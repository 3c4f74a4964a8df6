"""Feedback gains from the identified motor model, by a stated rule (IMC / lambda tuning).

Plant per wheel, in controller units: G(s) = gain / (tau s + 1) from PWM to counts/tick, time in
ticks. With the PI law u = kp e + kI * integral(e), choosing kp = tau / (gain * lam) and
kI = 1 / (gain * lam) cancels the motor's pole, so the loop is L(s) = 1 / (lam s): the closed loop
is first order with time constant lam. The firmware integrates the rate error once per tick
(I += e_rate, in counts), so kI is per tick, and the position error e_pos = ref - meas counts is
the same integral of the rate error: kI is shared between ki (on I, held while saturated) and kx
(on e_pos), one fifth and four fifths; either way a constant feed-forward error leaves a
constant travel lag of (error / (ki + kx)) counts and no drift. lam defaults to the motor's own tau,
never below LAM_MIN_TICKS ticks (the measured rate is a one-tick difference, a delay of about a
tick: at crossover 1/lam that costs 1/lam rad of phase margin). Both wheels share kp, ki and kx,
so the mean of the two wheels' gain and tau is used; the feed-forward carries the difference.
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.calibrate.model import MotorModel
from uktool.wire.params import SPECS

LAM_MIN_TICKS = 3.0
KI_SHARE = 0.2  # of kI on ki; the rest on kx

RULE = (
    "IMC (lambda) tuning of a PI on the first-order model: kp = tau / (K lam), "
    "ki + kx = 1 / (K lam) per tick, ki = 1/5 and kx = 4/5 of it; K and tau are the mean of "
    "the two wheels, lam = {lam:g} ticks"
)


@dataclass(frozen=True)
class Gains:
    """Suggested controller gains (real units of the params) and the rule that made them."""

    kp: float
    ki: float
    kx: float
    lam_ticks: float
    rule: str


# Clamp a gain to what the parameter can hold.
def _fit_param(name: str, value: float) -> float:
    sp = SPECS[name]
    return min(max(value, sp.to_real(sp.raw_min)), sp.to_real(sp.raw_max))


# Gains for two wheels' models with closed-loop time constant lam (ticks; None: the mean tau).
def suggest_gains(left: MotorModel, right: MotorModel, lam_ticks: float | None = None) -> Gains:
    gain = (left.gain + right.gain) / 2.0
    tau = (left.tau_ticks + right.tau_ticks) / 2.0
    lam = max(lam_ticks if lam_ticks is not None else tau, LAM_MIN_TICKS)
    k_i = 1.0 / (gain * lam)
    return Gains(
        kp=_fit_param("kp", tau / (gain * lam)),
        ki=_fit_param("ki", KI_SHARE * k_i),
        kx=_fit_param("kx", (1.0 - KI_SHARE) * k_i),
        lam_ticks=lam,
        rule=RULE.format(lam=round(lam, 2)),
    )


# Feed-forward gain and dead-band compensation of one wheel: (ff PWM per count/tick, PWM).
def feed_forward(m: MotorModel) -> tuple[float, int]:
    return _fit_param("ff_left", 1.0 / m.gain), round(min(m.threshold_pwm, 1024.0))
