"""Device parameters in real units: the conversion to and from the raw values on the wire.

The protocol definition (protocol/uktool-protocol.yaml `params`) gives every parameter an id, a
storage type, a unit, a raw range and an optional format. Q16.16 parameters (gains, the STOP ramp)
travel as value × 65536; the others are whole numbers in their unit. Missions (`controller:`),
`uktool config`, `uktool calibrate` and the parameter backup files all speak real units and go
through this module. Pure functions only; nothing here talks to a device.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uktool.errors import InputError
from uktool.protocol import generated as g

Q16_ONE = 65536
BACKUP_FORMAT = "uktool-params"
BACKUP_VERSION = 1


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of the protocol definition."""

    id: int
    name: str
    storage: str  # i32, u16, u8, u32
    unit: str
    raw_min: int
    raw_max: int
    raw_default: int
    format: str | None  # "Q16.16" or None (whole numbers)

    @property
    def q16(self) -> bool:
        """True when the raw value is the real value × 65536."""
        return self.format == "Q16.16"

    # The real value of a raw value (float for Q16.16, int otherwise).
    def to_real(self, raw: int) -> float | int:
        return raw / Q16_ONE if self.q16 else int(raw)

    # The raw value of a real value, checked; errors name `source` and `field`.
    def to_raw(self, value: float, source: str, field: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise InputError(source, field, f"must be a finite number in {self.unit}, "
                                            f"got {value!r}")
        if self.q16:
            raw = round(value * Q16_ONE)
        elif float(value).is_integer():
            raw = int(value)
        else:
            raise InputError(source, field, f"must be a whole number of {self.unit}, "
                                            f"got {value:g}")
        if not self.raw_min <= raw <= self.raw_max:
            raise InputError(source, field, f"must be in {self.range_text()}, got {value:g}")
        return raw

    # "[0, 256] PWM per (count/tick)": the allowed range in real units.
    def range_text(self) -> str:
        lo, hi = self.to_real(self.raw_min), self.to_real(self.raw_max)
        return f"[{lo:g}, {hi:g}] {self.unit}"

    # A raw value for people: "8 PWM per (count/tick)".
    def describe(self, raw: int) -> str:
        return f"{self.to_real(raw):g} {self.unit}"


SPECS: dict[str, ParamSpec] = {p[1]: ParamSpec(*p) for p in g.PARAMS}


# The definition of parameter `name`; an unknown name is an InputError listing the known ones.
def spec(name: str, source: str = "parameter", field: str | None = None) -> ParamSpec:
    try:
        return SPECS[name]
    except KeyError:
        raise InputError(source, field if field is not None else name,
                         f"unknown device parameter (known: {', '.join(SPECS)})") from None


# Parse a value typed on the command line ("8", "0.5", "1e-2") into real units.
def parse_value(name: str, text: str, source: str = "command line") -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(source, name, f"expected a number in {spec(name).unit}, "
                                       f"got {text!r}") from None
    if not math.isfinite(value):
        raise InputError(source, name, f"expected a finite number, got {text!r}")
    return value


# Mission-style `controller:` values (real units, by name) as raw device values, all checked.
def controller_to_raw(values: dict[str, float], source: str,
                      prefix: str = "controller") -> dict[str, int]:
    out: dict[str, int] = {}
    for name, value in values.items():
        field = f"{prefix}.{name}" if prefix else name
        out[name] = spec(name, source, field).to_raw(value, source, field)
    return out


# Raw device values as real units by name (the inverse of controller_to_raw).
def raw_to_real(raw: dict[str, int]) -> dict[str, float | int]:
    return {name: spec(name).to_real(value) for name, value in raw.items()}


@dataclass(frozen=True)
class DeviceIdentity:
    """What a backup records about the device it came from."""

    schema_hash: int
    firmware: str  # "1.0.0"
    build_id: int
    board: str


# The JSON document of a parameter backup (values in real units, raw values beside them).
def backup_document(identity: DeviceIdentity, raw: dict[str, int], saved_utc: str,
                    port: str) -> dict:
    return {
        "format": BACKUP_FORMAT, "version": BACKUP_VERSION,
        "schema_hash": f"0x{identity.schema_hash:08X}",
        "firmware": identity.firmware, "build_id": f"{identity.build_id:08x}",
        "board": identity.board, "port": port, "saved_utc": saved_utc,
        "params": {name: {"value": spec(name).to_real(v), "raw": v, "unit": spec(name).unit}
                   for name, v in raw.items()},
    }


# Check a backup document against the device's schema hash and every parameter's range;
# returns the raw values to write. Nothing is written unless everything is valid.
def parse_backup(doc: object, source: str, device_schema_hash: int) -> dict[str, int]:
    if not isinstance(doc, dict) or doc.get("format") != BACKUP_FORMAT:
        raise InputError(source, "format", f"not a uktool parameter backup (expected format "
                                           f"{BACKUP_FORMAT!r})")
    if doc.get("version") != BACKUP_VERSION:
        raise InputError(source, "version", f"expected {BACKUP_VERSION}, got "
                                            f"{doc.get('version')!r}")
    file_hash = _hash_of(doc.get("schema_hash"), source)
    if file_hash != device_schema_hash:
        raise InputError(source, "schema_hash",
                         f"the backup is for schema 0x{file_hash:08X}, the device runs schema "
                         f"0x{device_schema_hash:08X}; parameters may differ in meaning, "
                         f"refusing to restore")
    params = doc.get("params")
    if not isinstance(params, dict) or not params:
        raise InputError(source, "params", "must be a non-empty mapping of parameters")
    return {name: _backup_value(name, entry, source) for name, entry in params.items()}


# The schema hash of a backup as an integer ("0x8700C1B2" or a number).
def _hash_of(value: object, source: str) -> int:
    try:
        return int(value, 0) if isinstance(value, str) else int(value)  # type: ignore[arg-type]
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
            raise InputError(source, f"{field}.raw",
                             f"must be in [{sp.raw_min}, {sp.raw_max}], got {raw}")
        return raw
    value = entry.get("value") if isinstance(entry, dict) else entry
    return sp.to_raw(value, source, field)  # type: ignore[arg-type]
