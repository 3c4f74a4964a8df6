"""The runs calibration makes, as per-tick PWM sequences, and the tables that command them.

The protocol has no raw-PWM command, so calibration runs trajectory tables with the feedback
gains at zero: with kp = ki = kx = 0, deadband = 0 and ff = 1.0 (65536 in Q16.16) the controller
outputs pwm = ff * ref_rate = the reference rate's integer part, so a table whose rate is a
staircase of whole counts per tick commands that staircase of PWM values exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uktool.trajectory.format import Segment, Table, TableHeader, encode_table

FF_UNITY_Q16 = 65536  # ff = 1.0: one PWM unit per count/tick of reference
SLOPE = 0
STEP_SHIFT = 32  # slope payloads in whole counts/tick per tick: a rate step is its own payload

# The PWM sweep for one direction: (fraction of the top PWM, hold in units of the level hold).
# It starts with a step from rest (step response), walks down through the threshold, coasts to a
# stop from the lowest level, then steps up to half and coasts again: the coasts (PWM 0, where
# the dead band does not matter) are what tell friction from dead band.
SWEEP_LEVELS = (
    (1.0, 2.0),
    (0.8, 1.0),
    (0.6, 1.0),
    (0.45, 1.0),
    (0.3, 1.0),
    (0.2, 1.0),
    (0.12, 1.0),
    (0.06, 1.0),
    (0.0, 1.5),
    (0.5, 1.0),
    (0.0, 1.5),
)
DIRECTION_PWM_FRACTION = 0.45  # of the top PWM, for the direction check and the first step
DIRECTION_ON_TICKS, DIRECTION_OFF_TICKS = 30, 40


@dataclass(frozen=True)
class Experiment:
    """Per-tick PWM commands of one run (index k is run tick k + 1) and what each part is."""

    left: np.ndarray  # int PWM per tick
    right: np.ndarray
    parts: tuple[tuple[str, int, int], ...]  # (label, first tick index, end tick index)

    @property
    def ticks(self) -> int:
        """Length of the run in ticks."""
        return len(self.left)


# The direction check: the left motor alone at +pwm, a pause, then the right motor alone.
def direction_experiment(pwm: int) -> Experiment:
    on, off = DIRECTION_ON_TICKS, DIRECTION_OFF_TICKS
    one = np.r_[np.full(on, pwm), np.zeros(off)].astype(int)
    zero = np.zeros(on + off, dtype=int)
    return Experiment(
        np.r_[one, zero],
        np.r_[zero, one],
        (("left", 0, on + off), ("right", on + off, 2 * (on + off))),
    )


# The sweep: both wheels together, forward then backward, each level held `hold` ticks.
def sweep_experiment(top_pwm: int, hold: int) -> Experiment:
    seq: list[np.ndarray] = []
    parts = []
    start = 0
    for label, sign in (("forward", 1), ("backward", -1)):
        block = [
            np.full(max(1, round(h * hold)), sign * round(f * top_pwm)) for f, h in SWEEP_LEVELS
        ]
        seq += block
        n = sum(len(b) for b in block)
        parts.append((label, start, start + n))
        start += n
    pwm = np.concatenate(seq).astype(int)
    return Experiment(pwm, pwm.copy(), tuple(parts))


# Hand turning: both motors off (pwm 0) for up to `ticks` ticks while a person turns a wheel.
def still_experiment(ticks: int) -> Experiment:
    zero = np.zeros(ticks, dtype=int)
    return Experiment(zero, zero.copy(), (("still", 0, ticks),))


# Segments that make the reference rate (= PWM with ff 1.0) follow a per-tick sequence:
# a one-tick SLOPE per change of level, then a SLOPE 0 that holds it.
def segments_for(pwm: np.ndarray) -> tuple[Segment, ...]:
    out: list[Segment] = []
    prev, k, n = 0, 0, len(pwm)
    while k < n:
        level = int(pwm[k])
        end = k
        while end < n and int(pwm[end]) == level:
            end += 1
        if level != prev:
            out.append(Segment(SLOPE, 1, level - prev))
            if end - k > 1:
                out.append(Segment(SLOPE, end - k - 1, 0))
        elif out and out[-1].slope == 0:
            out[-1] = Segment(SLOPE, out[-1].ticks + end - k, 0)
        else:
            out.append(Segment(SLOPE, end - k, 0))
        prev, k = level, end
    return tuple(out)


# The trajectory table of an experiment for a device with this period and encoder resolution.
def experiment_table(
    exp: Experiment,
    period_us: int,
    counts_per_rev: int,
    wheel_radius_um: int = 32_500,
    track_width_um: int = 200_000,
) -> bytes:
    header = TableHeader(
        period_us, counts_per_rev, wheel_radius_um, track_width_um, exp.ticks, STEP_SHIFT, 0
    )
    return encode_table(Table(header, segments_for(exp.left), segments_for(exp.right)))
