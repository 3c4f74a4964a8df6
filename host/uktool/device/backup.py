"""Parameter backups: the JSON file of `uktool config backup` (and of `uktool calibrate`), read
back by `uktool config restore`. Values are in real units with the raw values beside them; the
file records the device's schema hash and a restore refuses another schema.
"""

from __future__ import annotations

import datetime as dt
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uktool.device.session import Device
from uktool.errors import InputError
from uktool.wire import generated as g
from uktool.wire.params import spec

BACKUP_FORMAT = "uktool-params"
BACKUP_VERSION = 1


@dataclass(frozen=True)
class DeviceIdentity:
    """What a backup records about the device it came from."""

    schema_hash: int
    firmware: str  # "1.0.0"
    build_id: int
    board: str


# The JSON document of a parameter backup (values in real units, raw values beside them).
def backup_document(
    identity: DeviceIdentity, raw: dict[str, int], saved_utc: str, port: str
) -> dict:
    return {
        "format": BACKUP_FORMAT,
        "version": BACKUP_VERSION,
        "schema_hash": f"0x{identity.schema_hash:08X}",
        "firmware": identity.firmware,
        "build_id": f"{identity.build_id:08x}",
        "board": identity.board,
        "port": port,
        "saved_utc": saved_utc,
        "params": {
            name: {"value": spec(name).to_real(v), "raw": v, "unit": spec(name).unit}
            for name, v in raw.items()
        },
    }


# Check a backup document against the device's schema hash and every parameter's range;
# returns the raw values to write. Nothing is written unless everything is valid.
def parse_backup(doc: object, source: str, device_schema_hash: int) -> dict[str, int]:
    if not isinstance(doc, dict) or doc.get("format") != BACKUP_FORMAT:
        raise InputError(
            source, "format", f"not a uktool parameter backup (expected format {BACKUP_FORMAT!r})"
        )
    if doc.get("version") != BACKUP_VERSION:
        raise InputError(
            source, "version", f"expected {BACKUP_VERSION}, got {doc.get('version')!r}"
        )
    file_hash = _hash_of(doc.get("schema_hash"), source)
    if file_hash != device_schema_hash:
        raise InputError(
            source,
            "schema_hash",
            f"the backup is for schema 0x{file_hash:08X}, the device runs schema "
            f"0x{device_schema_hash:08X}; parameters may differ in meaning, "
            f"refusing to restore",
        )
    params = doc.get("params")
    if not isinstance(params, dict) or not params:
        raise InputError(source, "params", "must be a non-empty mapping of parameters")
    return {name: _backup_value(name, entry, source) for name, entry in params.items()}


# The schema hash of a backup as an integer ("0x8700C1B2" or a number).
def _hash_of(value: object, source: str) -> int:
    try:
        if isinstance(value, str):
            return int(value, 0)
        number: Any = value  # int() decides what converts; its TypeError is the answer below
        return int(number)
    except (TypeError, ValueError):
        raise InputError(source, "schema_hash", f"expected a hex number, got {value!r}") from None


# One backup entry as a checked raw value: `raw` is exact and wins; `value` alone is converted.
def _backup_value(name: str, entry: object, source: str) -> int:
    field = f"params.{name}"
    sp = spec(name, source, field)
    if isinstance(entry, dict) and "raw" in entry:
        raw = entry["raw"]
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise InputError(source, f"{field}.raw", f"must be an integer, got {raw!r}")
        if not sp.raw_min <= raw <= sp.raw_max:
            raise InputError(
                source, f"{field}.raw", f"must be in [{sp.raw_min}, {sp.raw_max}], got {raw}"
            )
        return raw
    value = entry.get("value") if isinstance(entry, dict) else entry
    return sp.to_raw(value, source, field)


# The identity a parameter backup records, from the device's INFO.
def identity_of(dev: Device) -> DeviceIdentity:
    info = dev.info
    assert info is not None
    return DeviceIdentity(
        info.schema_hash,
        f"{info.fw_major}.{info.fw_minor}.{info.fw_patch}",
        info.build_id,
        g.Board(info.board).name,
    )


# Write the backup file of raw parameter values (JSON, `uktool config restore` reads it).
def write_backup(dev: Device, raw: dict[str, int], path: Path) -> None:
    now = dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
    doc = backup_document(identity_of(dev), raw, now, dev.port)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    tmp.replace(path)
