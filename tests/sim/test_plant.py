"""Plant model: the physics of each term, and the Python model against the C one (plant.c)."""

from __future__ import annotations

import itertools
import math
import subprocess
from dataclasses import replace

import pytest

from uktool.errors import InputError
from uktool.sim import avr
from uktool.sim.plant import (
    STEP_S,
    PlantParams,
    PlantState,
    advance,
    counts,
    quadrature_phase,
    step,
)

P = PlantParams()


def run(params: PlantParams, duty: tuple[float, float], seconds: float) -> PlantState:
    """The plant from rest after `seconds` at constant duty."""
    return advance(params, PlantState(), duty, round(seconds / STEP_S))


def test_steady_state_rate_is_gain_times_duty_above_deadband_minus_friction():
    s = run(P, (0.6, -0.4), 20 * P.time_constant_s)
    k, d, f = P.gain_radps_per_duty, P.deadband_duty, P.friction_radps
    assert s.rate_radps[0] == pytest.approx(k * (0.6 - d) - f, rel=1e-6)
    assert s.rate_radps[1] == pytest.approx(-(k * (0.4 - d) - f), rel=1e-6)


def test_lag_reaches_63_percent_after_one_time_constant():
    s = run(P, (0.8, 0.8), P.time_constant_s)
    final = P.gain_radps_per_duty * (0.8 - P.deadband_duty) - P.friction_radps
    assert s.rate_radps[0] / final == pytest.approx(1 - math.exp(-1), rel=1e-6)


def test_angle_is_the_integral_of_the_rate():
    s = run(P, (0.8, 0.0), P.time_constant_s)
    tau = P.time_constant_s
    final = P.gain_radps_per_duty * (0.8 - P.deadband_duty) - P.friction_radps
    expected = final * (tau - tau * (1 - math.exp(-1)))  # ∫0^τ w∞ (1 − e^{−t/τ}) dt
    assert s.angle_rad[0] == pytest.approx(expected, rel=1e-9)


def test_deadband_and_stiction_hold_the_wheel():
    in_band = run(P, (P.deadband_duty, -P.deadband_duty), 0.5)
    assert in_band.angle_rad == (0.0, 0.0)
    # drive just below the friction: stays at rest
    weak = P.deadband_duty + 0.99 * P.friction_radps / P.gain_radps_per_duty
    assert run(P, (weak, weak), 0.5).angle_rad == (0.0, 0.0)


def test_friction_stops_a_coasting_wheel_in_finite_time():
    s = run(P, (1.0, 1.0), 0.5)
    w0 = s.rate_radps[0]
    t_stop = P.time_constant_s * math.log(1 + w0 / P.friction_radps)
    coasting = advance(P, s, (0.0, 0.0), round(t_stop / STEP_S) + 2)
    assert coasting.rate_radps == (0.0, 0.0)
    almost = advance(P, s, (0.0, 0.0), round(t_stop / STEP_S) - 20)
    assert almost.rate_radps[0] > 0


def test_reversing_passes_through_zero_exactly():
    s = run(P, (1.0, 1.0), 0.3)
    w0, tau, f = s.rate_radps[0], P.time_constant_s, P.friction_radps
    drive = -P.gain_radps_per_duty * (1 - P.deadband_duty)
    t0 = tau * math.log((w0 - (drive - f)) / (f - drive))  # friction opposes +w until zero
    t = 0.1
    expected = (drive + f) * (1 - math.exp(-(t - t0) / tau))  # then opposes −w
    s = advance(P, s, (-1.0, -1.0), round(t / STEP_S))
    assert s.rate_radps[0] == pytest.approx(expected, rel=1e-9)


def test_gain_mismatch_scales_each_wheel():
    m = P.with_mismatch(0.2)
    s = run(m, (0.5, 0.5), 1.0)
    k, d, f = P.gain_radps_per_duty, P.deadband_duty, P.friction_radps
    assert s.rate_radps[0] == pytest.approx(1.2 * k * (0.5 - d) - f, rel=1e-6)
    assert s.rate_radps[1] == pytest.approx(0.8 * k * (0.5 - d) - f, rel=1e-6)


def test_blocked_wheel_does_not_turn_after_its_time():
    b = replace(P, block_at_s=(0.2, None))
    s = run(b, (0.7, 0.7), 0.2)
    angle_at_block = s.angle_rad[0]
    s = advance(b, s, (0.7, 0.7), 3000)
    assert s.angle_rad[0] == angle_at_block and s.rate_radps[0] == 0.0
    assert s.rate_radps[1] > 0


def test_straight_line_and_spin_in_place():
    straight = run(P, (0.6, 0.6), 1.0)
    assert straight.x_m == pytest.approx(P.wheel_radius_m * straight.angle_rad[0], rel=1e-12)
    assert abs(straight.y_m) < 1e-15 and straight.heading_rad == 0.0
    spin = run(P, (-0.6, 0.6), 1.0)
    assert math.hypot(spin.x_m, spin.y_m) < 1e-12
    expected = 2 * P.wheel_radius_m * spin.angle_rad[1] / P.track_width_m
    assert spin.heading_rad == pytest.approx(expected, rel=1e-12)


def test_constant_wheel_rates_drive_a_circle_of_the_kinematic_radius():
    # R = W/2 (wr + wl)/(wr − wl) at steady state; the pose stays on that circle
    s = run(P, (0.2, 0.9), 1.0)  # settled: both rates constant
    wl, wr = s.rate_radps
    radius = P.track_width_m / 2 * (wr + wl) / (wr - wl)
    omega = P.wheel_radius_m * (wr - wl) / P.track_width_m
    x0, y0, h0 = s.x_m, s.y_m, s.heading_rad
    cx, cy = x0 - radius * math.sin(h0), y0 + radius * math.cos(h0)
    s = advance(P, s, (0.2, 0.9), round(math.pi / omega / STEP_S))  # half a turn
    assert math.hypot(s.x_m - cx, s.y_m - cy) == pytest.approx(radius, rel=1e-6)
    assert s.heading_rad - h0 == pytest.approx(math.pi, abs=omega * STEP_S)


def test_counts_quantise_the_angle_with_sign():
    s = replace(PlantState(), angle_rad=(2 * math.pi, -1e-9))
    assert counts(P, s, 0) == P.counts_per_rev
    assert counts(P, s, 1) == -1


def test_quadrature_phases_are_gray_code_with_b_leading():
    seq = [quadrature_phase(n) for n in range(-2, 6)]
    assert seq[2:6] == [(0, 0), (0, 1), (1, 1), (1, 0)]
    for a, b in itertools.pairwise(seq):
        assert sum(x != y for x, y in zip(a, b, strict=True)) == 1  # one pin changes per count


class Robot:
    """A mission robot section as uktool.mission provides it."""

    wheel_radius_m = 0.05
    track_width_m = 0.3
    counts_per_rev = 2000
    max_wheel_speed_mps = 0.4


def test_params_from_robot_section_and_bad_values():
    p = PlantParams.from_robot(Robot(), time_constant_s=0.02)
    assert p.gain_radps_per_duty == pytest.approx(1.5 * 0.4 / 0.05)
    assert (p.counts_per_rev, p.time_constant_s) == (2000, 0.02)
    with pytest.raises(InputError, match=r"m.yaml: time_constant_s: must be > 0 s, got -1"):
        PlantParams.from_robot(Robot(), source="m.yaml", time_constant_s=-1.0)
    with pytest.raises(InputError, match=r"m.yaml: tau: unknown plant option"):
        PlantParams.from_robot(Robot(), source="m.yaml", tau=0.1)


def test_single_step_matches_the_closed_form_lag():
    s = step(P, PlantState(), (1.0, 0.0))
    w_inf = P.gain_radps_per_duty * (1 - P.deadband_duty) - P.friction_radps
    assert s.rate_radps[0] == pytest.approx(w_inf * (1 - math.exp(-STEP_S / P.time_constant_s)))


# --- Python vs C ------------------------------------------------------------------------------

SEQUENCE = [
    (0.5, -0.3, 1000),
    (1.0, 1.0, 2500),
    (-0.8, 0.9, 3000),
    (0.03, -0.02, 5000),
    (0.0, 0.0, 4000),
    (-1.2, 0.2, 2000),
    (0.11, 0.7, 7000),
    (0.6, -0.6, 1),
]


@pytest.fixture(scope="module")
def plant_driver():
    """The C plant driver, built by firmware/sim/Makefile."""
    why = avr.tools_missing()
    if why:
        pytest.skip(why)
    avr.build()
    return avr.PLANT_DRIVER


@pytest.mark.parametrize(
    "params",
    [
        P,
        P.with_mismatch(0.2),
        replace(P, friction_radps=2.0, deadband_duty=0.1, time_constant_s=0.01),
        replace(P, counts_per_rev=48, wheel_radius_m=0.05, track_width_m=0.31),
        replace(P, block_at_s=(None, 0.7), gain_mismatch=(-0.2, 0.1)),
    ],
    ids=["default", "mismatch", "friction", "geometry", "blocked"],
)
def test_python_plant_matches_c_plant(plant_driver, params):
    text = "".join(f"{a} {b} {n}\n" for a, b, n in SEQUENCE)
    out = subprocess.run(
        [str(plant_driver), *params.harness_args()],
        input=text,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\n")
    state = PlantState()
    for (a, b, n), line in zip(SEQUENCE, out, strict=False):
        state = advance(params, state, (a, b), n)
        c = [float(v) for v in line.split()]
        py = [
            state.t_s,
            *state.rate_radps,
            *state.angle_rad,
            state.x_m,
            state.y_m,
            state.heading_rad,
        ]
        for cv, pv in zip(c[:8], py, strict=True):
            assert cv == pytest.approx(pv, rel=1e-9, abs=1e-12)
        assert (int(c[8]), int(c[9])) == (counts(params, state, 0), counts(params, state, 1))
