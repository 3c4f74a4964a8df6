"""Parameter backups: the document in real units, restore checks of schema and every value."""

from __future__ import annotations

import pytest

from uktool.device.backup import DeviceIdentity, backup_document, parse_backup
from uktool.errors import InputError
from uktool.wire import generated as g
from uktool.wire.params import SPECS


# A backup of the defaults for the device's own schema.
def _defaults_backup(schema_hash: int = g.SCHEMA_HASH) -> dict:
    ident = DeviceIdentity(schema_hash, "0.1.0", 1, "UNO")
    return backup_document(ident, {n: s.raw_default for n, s in SPECS.items()}, "t", "emu://")


def test_a_backup_round_trips_to_the_raw_values():
    doc = _defaults_backup()
    assert doc["schema_hash"] == f"0x{g.SCHEMA_HASH:08X}"
    assert doc["params"]["kp"] == {"value": 8.0, "raw": 524288, "unit": "PWM per (count/tick)"}
    assert parse_backup(doc, "b.json", g.SCHEMA_HASH) == {
        n: s.raw_default for n, s in SPECS.items()
    }


def test_restore_refuses_another_schema_naming_both_hashes():
    doc = _defaults_backup(0x12345678)
    with pytest.raises(InputError) as err:
        parse_backup(doc, "b.json", g.SCHEMA_HASH)
    assert "0x12345678" in str(err.value) and f"0x{g.SCHEMA_HASH:08X}" in str(err.value)
    assert err.value.field == "schema_hash"


def test_restore_validates_every_value_and_hand_edited_values():
    doc = _defaults_backup()
    doc["params"]["stall_pwm"]["raw"] = 5000
    with pytest.raises(
        InputError,
        match=r"b\.json: params\.stall_pwm\.raw: must be in "
        r"\[0, 1024\], got 5000",
    ):
        parse_backup(doc, "b.json", g.SCHEMA_HASH)
    doc = _defaults_backup()
    doc["params"]["kp"] = {"value": 12.5}  # edited by hand: the value is converted
    assert parse_backup(doc, "b.json", g.SCHEMA_HASH)["kp"] == 819200
    doc["params"]["ki"] = {"value": 100}
    with pytest.raises(InputError, match=r"params\.ki: must be in \[0, 64\]"):
        parse_backup(doc, "b.json", g.SCHEMA_HASH)
    with pytest.raises(InputError, match=r"b\.json: format: not a uktool parameter backup"):
        parse_backup({"params": {}}, "b.json", g.SCHEMA_HASH)
