"""Calibration's pure parts: the motor model, the fits, the tables, direction logic and gains."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uktool.calibrate import direction as dr
from uktool.calibrate.experiment import (
    FF_UNITY_Q16,
    direction_experiment,
    experiment_table,
    still_experiment,
    sweep_experiment,
)
from uktool.calibrate.fit import coast_friction, fit_motor
from uktool.calibrate.gains import feed_forward, suggest_gains
from uktool.calibrate.model import MotorModel, simulate, tick, to_real
from uktool.calibrate.procedure import (
    CalibrationError,
    agreed_counts_per_rev,
    counts_per_rev_from_turns,
)
from uktool.sim.controller import Gains, WheelController
from uktool.trajectory.executor import TableExecutor
from uktool.trajectory.format import decode_table

# The emulator's default plant in controller units (1440 counts, 100 Hz): 22.7 rad/s per duty.
DEFAULT = MotorModel(gain=0.0508, deadband_pwm=51.2, friction=0.69, tau_ticks=5.0)
MODELS = [
    DEFAULT,
    MotorModel(gain=0.03, deadband_pwm=250.0, friction=2.0, tau_ticks=15.0),  # sticky
    MotorModel(gain=0.09, deadband_pwm=20.0, friction=0.2, tau_ticks=3.0),
]  # quick


def test_steady_state_and_step_response_follow_the_closed_forms():
    m = DEFAULT
    u = 600.0
    y_ss = m.gain * (u - m.threshold_pwm)
    travel = simulate(m, np.full(200, u))
    n = np.arange(1, 201)
    exact = y_ss * (n - m.tau_ticks * (1 - np.exp(-n / m.tau_ticks)))
    assert np.cumsum(travel) == pytest.approx(exact, rel=1e-9)
    assert m.steady_rate(u) == pytest.approx(y_ss) and m.steady_rate(-u) == pytest.approx(-y_ss)


def test_a_coasting_wheel_stops_after_the_friction_distance_and_stays():
    m = DEFAULT
    y0 = 20.0
    travel = simulate(m, np.zeros(100), y0=y0)
    expected = m.tau_ticks * y0 - m.friction * m.tau_ticks * math.log1p(y0 / m.friction)
    assert travel.sum() == pytest.approx(expected, rel=1e-9)
    stop = m.tau_ticks * math.log1p(y0 / m.friction)
    assert np.all(travel[math.ceil(stop) :] == 0.0)
    assert coast_friction(y0, expected, m.tau_ticks) == pytest.approx(m.friction, rel=1e-6)


def test_below_the_threshold_a_wheel_at_rest_does_not_move():
    m = DEFAULT
    assert tick(m, 0.0, m.threshold_pwm - 0.5) == (0.0, 0.0)
    assert tick(m, 0.0, -(m.threshold_pwm - 0.5)) == (0.0, 0.0)
    assert tick(m, 0.0, m.threshold_pwm + 5)[0] > 0.0


def test_real_units_match_the_plant_options():
    r = to_real(DEFAULT, 1440, 0.01)
    radps_per_rate = 2 * math.pi / 14.4
    assert r.gain_radps_per_duty == pytest.approx(0.0508 * 1024 * radps_per_rate)
    assert r.deadband_duty == pytest.approx(0.05)
    assert r.friction_radps == pytest.approx(0.69 * radps_per_rate)
    assert r.time_constant_s == pytest.approx(0.05)


# Telemetry of one direction of the sweep on a model: ticks and floor-quantised encoder counts.
def _telemetry(m: MotorModel, pwm: np.ndarray, keep: float = 1.0, seed: int = 0):
    travel = np.concatenate(([0.0], np.cumsum(simulate(m, pwm))))
    ticks = np.arange(1, len(pwm) + 2)
    if keep < 1.0:
        rng = np.random.default_rng(seed)
        mask = rng.random(len(ticks)) < keep
        mask[[0, -1]] = True
        ticks = ticks[mask]
    return ticks, np.floor(travel[ticks - 1] + 0.37)  # encoder phase at the start: arbitrary


@pytest.mark.parametrize("m", MODELS, ids=["default", "sticky", "quick"])
def test_the_fit_recovers_each_parameter_from_quantised_counts(m):
    hold = int(np.clip(round(4 * m.tau_ticks), 15, 100))
    exp = sweep_experiment(920, hold)
    _, a, b = exp.parts[0]
    pwm = exp.left[a:b]
    t, c = _telemetry(m, pwm)
    got = fit_motor(pwm, t, c).model
    assert got.gain == pytest.approx(m.gain, rel=0.01)
    assert got.tau_ticks == pytest.approx(m.tau_ticks, rel=0.02)
    assert got.deadband_pwm == pytest.approx(m.deadband_pwm, rel=0.03)
    assert got.friction == pytest.approx(m.friction, rel=0.15, abs=0.05)
    assert got.threshold_pwm == pytest.approx(m.threshold_pwm, rel=0.01)


def test_the_fit_tolerates_lost_telemetry_frames():
    exp = sweep_experiment(920, 20)
    _, a, b = exp.parts[0]
    pwm = exp.left[a:b]
    t, c = _telemetry(DEFAULT, pwm, keep=0.8, seed=3)
    got = fit_motor(pwm, t, c).model
    assert got.gain == pytest.approx(DEFAULT.gain, rel=0.01)
    assert got.tau_ticks == pytest.approx(DEFAULT.tau_ticks, rel=0.03)
    assert got.deadband_pwm == pytest.approx(DEFAULT.deadband_pwm, rel=0.05)


@pytest.mark.parametrize(
    "make",
    [
        lambda: sweep_experiment(900, 17),
        lambda: direction_experiment(415),
        lambda: still_experiment(500),
    ],
    ids=["sweep", "direction", "still"],
)
def test_tables_command_exactly_the_planned_pwm_through_the_controller(make):
    exp = make()
    table = decode_table(experiment_table(exp, 10_000, 1440))
    assert table.header.total_ticks == exp.ticks
    ex = TableExecutor(table)
    gains = Gains(0, 0, 0, FF_UNITY_Q16, 0, 1024)  # what calibration sets on the device
    ctl = (WheelController(), WheelController())
    for k in range(exp.ticks):
        ex.step()
        for w, planned in enumerate((exp.left, exp.right)):
            rate = ex.wheels[w].r >> 16
            pwm, _ = ctl[w].step(gains, rate, 0, 0, 0)
            assert pwm == planned[k], (k, w)


def test_direction_check_and_the_polarity_that_fixes_it():
    ok = dr.check_wheel("left", 400, 3, True, 415)
    assert ok.ok
    enc = dr.check_wheel("right", -400, 0, True, 415)  # counts down, wheel turned forward
    assert not enc.encoder_ok and enc.motor_forward
    assert dr.fixed_polarity(0, [ok, enc]) == 0b0010
    motor = dr.check_wheel("left", -400, 0, False, 415)  # wheel turned backward, counted with it
    assert motor.encoder_ok and not motor.motor_forward
    assert dr.fixed_polarity(0b0100, [motor]) == 0  # undoes a wrong motor bit
    both = dr.check_wheel("left", 400, 0, False, 415)  # backward turn, counts up
    assert dr.fixed_polarity(0, [both]) == 0b0101
    assert "swap its A and B wires (D3 (A) and D5 (B))" in dr.advice(enc)
    with pytest.raises(dr.WiringError, match="moved the right encoder"):
        dr.check_wheel("left", 2, 380, True, 415)
    with pytest.raises(dr.WiringError, match="the left encoder counted 0"):
        dr.check_wheel("left", 0, 0, True, 415)
    with pytest.raises(dr.WiringError, match="also moved the right encoder"):
        dr.check_wheel("left", 400, 200, True, 415)


def test_gains_follow_the_imc_rule():
    g = suggest_gains(DEFAULT, DEFAULT)
    assert g.lam_ticks == 5.0
    assert g.kp == pytest.approx(5.0 / (0.0508 * 5.0))
    assert g.ki + g.kx == pytest.approx(1 / (0.0508 * 5.0))
    assert g.ki == pytest.approx(0.2 * (g.ki + g.kx))
    assert suggest_gains(DEFAULT, DEFAULT, lam_ticks=1.0).lam_ticks == 3.0  # floor
    ff, db = feed_forward(DEFAULT)
    assert ff == pytest.approx(1 / 0.0508) and db == round(DEFAULT.threshold_pwm)


def test_the_suggested_gains_remove_a_feed_forward_error_within_a_few_lambda():
    m = DEFAULT
    g = suggest_gains(m, m)
    wrong_ff = 0.7 / m.gain  # a 30 % feed-forward error, as an uncalibrated wheel would have
    rates = _run_loop(m, g, wrong_ff, m.threshold_pwm, 10.0, 80)
    assert abs(rates[-20:].mean() - 10.0) < 0.05  # tracks in steady state
    # The position term makes the wheel catch up the travel it lost: a bounded overshoot.
    assert rates.max() < 10.0 * 1.15
    # No drift: the integrated error holds the missing 30 % of feed-forward, so the wheel lags
    # by a constant (ff error) / (ki + kx) counts at the start of each tick.
    lag = 10.0 * len(rates) - rates.sum() + 10.0
    assert lag == pytest.approx(0.3 * 10.0 / m.gain / (g.ki + g.kx), abs=0.1)
    open_loop = m.steady_rate(wrong_ff * 10.0 + m.threshold_pwm)
    err = np.abs(rates - 10.0)
    assert err[int(3 * g.lam_ticks) + 2] < 0.25 * abs(open_loop - 10.0)


# The firmware's per-tick loop on the model: measured rate = travel of the last tick.
def _run_loop(m: MotorModel, g, ff: float, db: float, ref: float, ticks: int) -> np.ndarray:
    y_state, meas, pos, ref_pos, integ = 0.0, 0.0, 0.0, 0.0, 0.0
    rates = []
    for _ in range(ticks):
        ref_pos += ref
        e = ref - meas
        integ += e
        u = ff * ref + db + g.kp * e + g.ki * integ + g.kx * (ref_pos - pos)
        y_state, meas = tick(m, y_state, max(-1024.0, min(1024.0, u)))
        pos += meas
        rates.append(meas)
    return np.array(rates)


def test_counts_per_revolution_from_hand_turns():
    assert counts_per_rev_from_turns("left", 2883, 2, 1440) == 1442
    with pytest.raises(CalibrationError, match="the left encoder counted 0 while the wheel"):
        counts_per_rev_from_turns("left", 0, 3, 1440)
    with pytest.raises(CalibrationError, match="backwards"):
        counts_per_rev_from_turns("right", -2880, 2, 1440)
    assert agreed_counts_per_rev({"left": 1438, "right": 1442}) == 1440
    with pytest.raises(CalibrationError, match="1440 and 1200"):
        agreed_counts_per_rev({"left": 1440, "right": 1200})
