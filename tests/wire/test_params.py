"""Device parameters in real units: conversion, range checks, and the backup document."""

from __future__ import annotations

import pytest

from uktool.device.backup import DeviceIdentity, backup_document, parse_backup
from uktool.device.upload import device_params
from uktool.errors import InputError
from uktool.wire import generated as g
from uktool.wire.params import SPECS, controller_to_raw, parse_value, raw_to_real, spec

IDENT = DeviceIdentity(g.SCHEMA_HASH, "0.1.0", 0x1234ABCD, "UNO")


def test_every_parameter_of_the_definition_is_known_with_its_format():
    assert list(SPECS) == [p[1] for p in g.PARAMS]
    assert {n for n, s in SPECS.items() if s.q16} == {"kp", "ki", "kx", "ff_left", "ff_right",
                                                        "stop_ramp"}


def test_q16_values_convert_exactly_and_round_trip():
    kp = spec("kp")
    assert kp.to_raw(8.0, "f", "kp") == 524288
    assert kp.to_real(524288) == 8.0
    assert kp.to_raw(0.5, "f", "kp") == 32768
    assert kp.to_raw(1 / 3, "f", "kp") == round(65536 / 3)  # nearest Q16.16 step
    for name, sp in SPECS.items():  # defaults survive the round trip
        assert sp.to_raw(sp.to_real(sp.raw_default), "f", name) == sp.raw_default


def test_whole_number_parameters_refuse_fractions_and_out_of_range_values():
    with pytest.raises(InputError, match=r"m\.yaml: controller\.deadband_left: must be a whole "
                                         r"number of PWM, got 2\.5"):
        controller_to_raw({"deadband_left": 2.5}, "m.yaml")
    with pytest.raises(InputError, match=r"controller\.kp: must be in \[0, 256\] PWM per "
                                         r"\(count/tick\), got 300"):
        controller_to_raw({"kp": 300}, "m.yaml")
    with pytest.raises(InputError, match=r"controller\.pwm_limit: must be in \[0, 1024\] PWM, "
                                         r"got -1"):
        controller_to_raw({"pwm_limit": -1}, "m.yaml")
    with pytest.raises(InputError, match=r"controller\.nope: unknown device parameter"):
        controller_to_raw({"nope": 1}, "m.yaml")


def test_workflow_device_params_is_the_shared_conversion():
    values = {"kp": 19.65, "deadband_right": 69, "polarity": 3}
    assert device_params(values, "m.yaml") == controller_to_raw(values, "m.yaml") == {
        "kp": round(19.65 * 65536), "deadband_right": 69, "polarity": 3}
    assert raw_to_real(controller_to_raw(values, "m.yaml"))["kp"] == pytest.approx(19.65,
                                                                                  abs=1e-5)


def test_command_line_values_parse_or_fail_naming_the_parameter():
    assert parse_value("kp", "1e1") == 10.0
    with pytest.raises(InputError, match="command line: kp: expected a number"):
        parse_value("kp", "fast")
    with pytest.raises(InputError, match="expected a finite number"):
        parse_value("kp", "nan")


# A backup of the defaults for the device's own schema.
def _defaults_backup(schema_hash: int = g.SCHEMA_HASH) -> dict:
    ident = DeviceIdentity(schema_hash, "0.1.0", 1, "UNO")
    return backup_document(ident, {n: s.raw_default for n, s in SPECS.items()}, "t", "emu://")


def test_a_backup_round_trips_to_the_raw_values():
    doc = _defaults_backup()
    assert doc["schema_hash"] == f"0x{g.SCHEMA_HASH:08X}"
    assert doc["params"]["kp"] == {"value": 8.0, "raw": 524288, "unit": "PWM per (count/tick)"}
    assert parse_backup(doc, "b.json", g.SCHEMA_HASH) == {n: s.raw_default
                                                           for n, s in SPECS.items()}


def test_restore_refuses_another_schema_naming_both_hashes():
    doc = _defaults_backup(0x12345678)
    with pytest.raises(InputError) as err:
        parse_backup(doc, "b.json", g.SCHEMA_HASH)
    assert "0x12345678" in str(err.value) and f"0x{g.SCHEMA_HASH:08X}" in str(err.value)
    assert err.value.field == "schema_hash"


def test_restore_validates_every_value_and_hand_edited_values():
    doc = _defaults_backup()
    doc["params"]["stall_pwm"]["raw"] = 5000
    with pytest.raises(InputError, match=r"b\.json: params\.stall_pwm\.raw: must be in "
                                         r"\[0, 1024\], got 5000"):
        parse_backup(doc, "b.json", g.SCHEMA_HASH)
    doc = _defaults_backup()
    doc["params"]["kp"] = {"value": 12.5}  # edited by hand: the value is converted
    assert parse_backup(doc, "b.json", g.SCHEMA_HASH)["kp"] == 819200
    doc["params"]["ki"] = {"value": 100}
    with pytest.raises(InputError, match=r"params\.ki: must be in \[0, 64\]"):
        parse_backup(doc, "b.json", g.SCHEMA_HASH)
    with pytest.raises(InputError, match=r"b\.json: format: not a uktool parameter backup"):
        parse_backup({"params": {}}, "b.json", g.SCHEMA_HASH)
