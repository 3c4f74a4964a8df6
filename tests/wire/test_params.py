"""Device parameters in real units: conversion and range checks."""

from __future__ import annotations

import pytest

from uktool.device.upload import device_params
from uktool.errors import InputError
from uktool.wire import generated as g
from uktool.wire.params import SPECS, controller_to_raw, parse_value, raw_to_real, spec


def test_every_parameter_of_the_definition_is_known_with_its_format():
    assert list(SPECS) == [p[1] for p in g.PARAMS]
    assert {n for n, s in SPECS.items() if s.q16} == {
        "kp",
        "ki",
        "kx",
        "ff_left",
        "ff_right",
        "stop_ramp",
    }


def test_q16_values_convert_exactly_and_round_trip():
    kp = spec("kp")
    assert kp.to_raw(8.0, "f", "kp") == 524288
    assert kp.to_real(524288) == 8.0
    assert kp.to_raw(0.5, "f", "kp") == 32768
    assert kp.to_raw(1 / 3, "f", "kp") == round(65536 / 3)  # nearest Q16.16 step
    for name, sp in SPECS.items():  # defaults survive the round trip
        assert sp.to_raw(sp.to_real(sp.raw_default), "f", name) == sp.raw_default


def test_whole_number_parameters_refuse_fractions_and_out_of_range_values():
    with pytest.raises(
        InputError,
        match=r"m\.yaml: controller\.deadband_left: must be a whole "
        r"number of PWM, got 2\.5",
    ):
        controller_to_raw({"deadband_left": 2.5}, "m.yaml")
    with pytest.raises(
        InputError,
        match=r"controller\.kp: must be in \[0, 256\] PWM per "
        r"\(count/tick\), got 300",
    ):
        controller_to_raw({"kp": 300}, "m.yaml")
    with pytest.raises(
        InputError,
        match=r"controller\.pwm_limit: must be in \[0, 1024\] PWM, "
        r"got -1",
    ):
        controller_to_raw({"pwm_limit": -1}, "m.yaml")
    with pytest.raises(InputError, match=r"controller\.nope: unknown device parameter"):
        controller_to_raw({"nope": 1}, "m.yaml")


def test_workflow_device_params_is_the_shared_conversion():
    values = {"kp": 19.65, "deadband_right": 69, "polarity": 3}
    assert (
        device_params(values, "m.yaml")
        == controller_to_raw(values, "m.yaml")
        == {"kp": round(19.65 * 65536), "deadband_right": 69, "polarity": 3}
    )
    assert raw_to_real(controller_to_raw(values, "m.yaml"))["kp"] == pytest.approx(19.65, abs=1e-5)


def test_command_line_values_parse_or_fail_naming_the_parameter():
    assert parse_value("kp", "1e1") == 10.0
    with pytest.raises(InputError, match="command line: kp: expected a number"):
        parse_value("kp", "fast")
    with pytest.raises(InputError, match="expected a finite number"):
        parse_value("kp", "nan")
