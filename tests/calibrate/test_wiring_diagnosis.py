"""The wiring check's pure diagnosis (uktool.calibrate.wiring) against injected faults: the
oracle computes what the person and the encoders would show, the diagnosis must name the fault,
and the polarity fix it proposes must make the same robot check clean."""

from __future__ import annotations

import pytest

from uktool.calibrate.wiring import (
    DEADBAND_MAX_PWM,
    Seen,
    diagnose,
    parse_saw,
    polarity_fix,
    report_lines,
)
from uktool.errors import InputError
from uktool.sim.wiring import WIRING_FAULTS

from .wiring_oracle import right_polarity, saw_text, synthetic_tests

# The findings each injected fault must produce, and whether polarity can fix it.
EXPECTED = {
    "motors_swapped": ({"motors_swapped"}, True),
    "encoders_swapped": ({"encoders_swapped"}, True),
    "left_motor_inverted": ({"left_motor_inverted"}, True),
    "right_motor_inverted": ({"right_motor_inverted"}, True),
    "left_encoder_inverted": ({"left_encoder_inverted"}, True),
    "right_encoder_inverted": ({"right_encoder_inverted"}, True),
    "left_encoder_no_a": ({"left_encoder_channel_missing"}, False),
    "left_encoder_no_b": ({"left_encoder_channel_missing"}, False),
    "right_encoder_no_a": ({"right_encoder_channel_missing"}, False),
    "right_encoder_no_b": ({"right_encoder_channel_missing"}, False),
    "no_motor_power": ({"no_counts"}, False),
}
COMBOS = [
    ("motors_swapped", "encoders_swapped"),
    ("motors_swapped", "left_motor_inverted", "right_encoder_inverted"),
    ("encoders_swapped", "left_encoder_inverted", "right_motor_inverted"),
    ("motors_swapped", "encoders_swapped", "left_motor_inverted", "left_encoder_inverted"),
]


def test_every_plant_fault_has_an_expected_diagnosis():
    assert set(EXPECTED) == set(WIRING_FAULTS)


def test_a_clean_robot_is_clean():
    d = diagnose(synthetic_tests((), 0), 0)
    assert d.ok and d.findings == ()
    assert report_lines(d, synthetic_tests((), 0))[-1].startswith("wiring OK")


@pytest.mark.parametrize("fault", WIRING_FAULTS)
def test_each_fault_is_named_and_fixed_where_polarity_can(fault):
    names, fixable = EXPECTED[fault]
    d = diagnose(synthetic_tests((fault,), 0), 0)
    assert {f.fault for f in d.findings} == names
    assert all(f.wire_fix for f in d.findings)
    if fixable:
        assert d.polarity_after == right_polarity((fault,))
        assert all(f.param_fix for f in d.findings)
        assert diagnose(synthetic_tests((fault,), d.polarity_after), d.polarity_after).ok
    else:
        assert d.polarity_after is None


@pytest.mark.parametrize("faults", COMBOS, ids="+".join)
@pytest.mark.parametrize("polarity", [0, 0b001010])
def test_combined_faults_fixed_from_any_starting_polarity(faults, polarity):
    d = diagnose(synthetic_tests(faults, polarity), polarity)
    assert not d.ok and d.polarity_after == right_polarity(faults)
    assert diagnose(synthetic_tests(faults, d.polarity_after), d.polarity_after).ok


def test_a_wrong_polarity_on_good_wiring_is_undone():
    for polarity in (0b000001, 0b010000, 0b100000, 0b111111):
        d = diagnose(synthetic_tests((), polarity), polarity)
        assert not d.ok and d.polarity_after == 0, polarity


def test_missing_channel_names_the_encoder_and_both_pins():
    d = diagnose(synthetic_tests(("right_encoder_no_b",), 0), 0)
    (f,) = d.findings
    assert "D3" in f.problem and "D5" in f.problem and "flickered" in f.problem


def test_a_large_dead_band_is_reported():
    tests = synthetic_tests((), 0)
    slow = {
        o: t.__class__(
            o,
            t.forward.__class__(**{**t.forward.__dict__, "start_pwm": DEADBAND_MAX_PWM + 16}),
            t.back,
            t.seen,
        )
        for o, t in tests.items()
    }
    d = diagnose(slow, 0)
    assert {f.fault for f in d.findings} == {"left_deadband_large", "right_deadband_large"}
    assert diagnose(tests, 0).ok


def test_one_dead_output_and_an_unseen_wheel():
    tests = synthetic_tests(("no_motor_power",), 0)
    good = synthetic_tests((), 0)
    d = diagnose({"left": good["left"], "right": tests["right"]}, 0)
    assert [f.fault for f in d.findings] == ["right_output_dead"] and d.polarity_after is None
    unseen = good["left"].__class__("left", good["left"].forward, good["left"].back, Seen(None))
    d = diagnose({"left": unseen, "right": good["right"]}, 0)
    assert [f.fault for f in d.findings] == ["left_output_unseen"]


def test_saw_parsing():
    assert parse_saw(saw_text(("motors_swapped",), 0))["left"] == Seen("right", True)
    assert parse_saw("left=left-backward, right=none")["left"] == Seen("left", False)
    for bad in ("left=up,right=none", "left=none", "middle=none,left=none,right=none"):
        with pytest.raises(InputError):
            parse_saw(bad)


def test_polarity_fix_keeps_an_unknown_mapping():
    tests = synthetic_tests(("left_encoder_no_a",), 5)
    assert polarity_fix(tests, 5) == 5
