"""The teleop's pure parts: key decoding, the dead-man rule against a terminal's auto-repeat,
motion to wheel rates with the robot's geometry, odometry, the robot file."""

from __future__ import annotations

import math

import pytest

from uktool.errors import InputError
from uktool.teleop.control import (
    FIRST_HOLD_S,
    REPEAT_HOLD_S,
    Geometry,
    Motion,
    Pose,
    Teleop,
    advance,
    wheel_rates,
)
from uktool.teleop.keys import Key, KeyDecoder
from uktool.teleop.robotfile import geometry_for, load_geometry
from uktool.wire import generated as g

GEOM = Geometry(0.0325, 0.0325, 0.2, 1440, 0.01, "test")


def test_keys_decode_arrows_wasd_speed_and_quit_even_split_across_reads():
    dec = KeyDecoder()
    keys = dec.feed(b"\x1b[Aw\x1b[Ds d\x1bOC5+-q\x03\x1a\x04x")
    assert keys == [
        (Key.FORWARD, 0),
        (Key.FORWARD, 0),
        (Key.LEFT, 0),
        (Key.BACKWARD, 0),
        (Key.STOP, 0),
        (Key.RIGHT, 0),
        (Key.RIGHT, 0),
        (Key.LEVEL, 5),
        (Key.FASTER, 0),
        (Key.SLOWER, 0),
        (Key.QUIT, 0),
        (Key.QUIT, 0),
        (Key.SUSPEND, 0),
        (Key.QUIT, 0),
    ]
    assert dec.feed(b"\x1b") == [] and dec.feed(b"[") == []
    assert dec.feed(b"B") == [(Key.BACKWARD, 0)]
    assert dec.feed(b"\x1b[5~") == []  # page up and the like: ignored


# The motion at each of `times` after a press at 0 and auto-repeats at `repeats` (s).
def motions(repeats: list[float], times: list[float]) -> list[bool]:
    tp = Teleop(0.3, 0.2).press(Key.FORWARD, 0.0)
    out = []
    events = sorted(repeats)
    for t in times:
        while events and events[0] <= t:
            tp = tp.press(Key.FORWARD, events.pop(0))
        out.append(not tp.motion(t).still)
    return out


@pytest.mark.parametrize("delay_s", [0.25, 0.4, 0.49])
def test_holding_a_key_keeps_driving_through_the_repeat_delay(delay_s):
    repeats = [delay_s + k / 30 for k in range(90)]  # 30 Hz after the initial delay, 3 s
    times = [k * 0.01 for k in range(int((delay_s + 89 / 30) * 100))]
    assert all(motions(repeats, times))


@pytest.mark.parametrize("delay_s", [0.25, 0.5])
def test_releasing_stops_within_half_a_second(delay_s):
    last = delay_s + 30 / 30  # released after a second of repeats
    repeats = [delay_s + k / 30 for k in range(31)]
    after = motions(repeats, [last + 0.001, last + REPEAT_HOLD_S - 0.001, last + REPEAT_HOLD_S])
    assert after == [True, True, False] and REPEAT_HOLD_S <= 0.5
    tap = motions([], [FIRST_HOLD_S - 0.001, FIRST_HOLD_S])  # one press, no repeat
    assert tap == [True, False] and FIRST_HOLD_S <= 0.5


def test_space_and_quit_stop_at_once_and_speed_keys_step_levels():
    tp = Teleop(0.27, 0.2).press(Key.FORWARD, 0.0)
    assert tp.motion(0.1) == Motion(pytest.approx(0.09), 0.0)  # level 3 of 9
    assert tp.press(Key.STOP, 0.1).motion(0.1).still
    assert tp.press(Key.QUIT, 0.1).motion(0.1).still
    assert tp.press(Key.LEVEL, 0.1, 9).speed_mps == pytest.approx(0.27)
    assert tp.press(Key.FASTER, 0.1).level == 4 and tp.press(Key.SLOWER, 0.1).level == 2
    top = tp.press(Key.LEVEL, 0, 9)
    assert (
        top.press(Key.FASTER, 0).level == 9
        and tp.press(Key.LEVEL, 0, 1).press(Key.SLOWER, 0).level == 1
    )
    left = tp.press(Key.LEFT, 0.0).motion(0.1)
    assert left == Motion(0.0, pytest.approx(0.09 / 0.2))  # in place, wheels at ±0.045 m/s


def test_wheel_rates_in_counts_per_tick_from_the_geometry():
    # 0.1 m/s on a 32.5 mm wheel: 0.1 / (2π 0.0325) rev/s × 1440 counts × 0.01 s = 7.052 c/t
    r = wheel_rates(Motion(0.1, 0.0), GEOM)
    cpt = 0.1 / (2 * math.pi * 0.0325) * 1440 * 0.01
    assert r.left_q16 == r.right_q16 == round(cpt * 65536)
    assert r.left_mps == pytest.approx(0.1, abs=2e-6)
    spin = wheel_rates(Motion(0.0, 1.0), GEOM)  # 1 rad/s: wheels at ∓0.1 m/s on a 0.2 m track
    assert spin.left_q16 == -spin.right_q16 == -round(cpt * 65536)
    unequal = Geometry(0.03, 0.033, 0.2, 1440, 0.01, "test")
    r = wheel_rates(Motion(0.1, 0.0), unequal)
    assert r.left_q16 / r.right_q16 == pytest.approx(0.033 / 0.03, rel=1e-5)
    fast = wheel_rates(Motion(100.0, 0.0), GEOM)
    assert fast.left_q16 == fast.right_q16 == g.DRIVE_RATE_MAX_Q16


def test_odometry_straight_arc_and_a_new_drive_restarting_the_counts():
    counts_1m = round(1440 / (2 * math.pi * 0.0325))  # counts for 1 m of wheel travel
    p = advance(Pose(), counts_1m, counts_1m, 100, GEOM)
    assert (p.x_m, p.y_m, p.heading_rad) == (pytest.approx(1.0, abs=1e-3), 0.0, 0.0)
    quarter = round(counts_1m * math.pi * 0.1 / 2)  # right wheel drives a quarter turn in place
    p2 = advance(p, counts_1m - quarter, counts_1m + quarter, 200, GEOM)
    assert p2.heading_rad == pytest.approx(math.pi / 2, abs=1e-3)
    assert p2.x_m == pytest.approx(1.0, abs=1e-3)
    p3 = advance(p2, counts_1m, counts_1m, 50, GEOM)  # tick went back: a new DRIVE from 0
    assert p3.x_m == pytest.approx(1.0, abs=2e-3) and p3.y_m == pytest.approx(1.0, abs=2e-3)


def test_geometry_from_a_robot_file_a_mission_or_the_defaults(tmp_path):
    from tests.examples import EXAMPLES

    robot = tmp_path / "robot.yaml"
    robot.write_text("robot:\n  wheel_radius: {left: 0.031, right: 0.032}\n  track_width: 0.18\n")
    found = load_geometry(robot)
    geom = geometry_for(found, 1000, 10_000)
    assert (geom.wheel_radius_left_m, geom.wheel_radius_right_m) == (0.031, 0.032)
    assert geom.track_width_m == 0.18 and geom.counts_per_rev == 1000  # the device's
    assert "counts/rev of the device" in geom.source
    eight = geometry_for(load_geometry(EXAMPLES / "figure-eight.yaml"), 1000, 10_000)
    assert (eight.wheel_radius_left_m, eight.track_width_m, eight.counts_per_rev) == (
        0.03,
        0.17,
        1440,
    )
    default = geometry_for(load_geometry(None), 1440, 10_000)
    assert (default.wheel_radius_left_m, default.track_width_m) == (0.0325, 0.2)
    assert load_geometry(None).top_speed_mps == 0.3
    robot.write_text("robot:\n  wheel_radius: -1\n")
    with pytest.raises(InputError, match=r"robot.yaml: robot.wheel_radius: must be a positive"):
        load_geometry(robot)
