"""Device parameters in real units: the conversion to and from the raw values on the wire.

The protocol definition (protocol/uktool-protocol.yaml `params`) gives every parameter an id, a
storage type, a unit, a raw range and an optional format. Q16.16 parameters (gains, the STOP ramp)
travel as value × 65536; the others are whole numbers in their unit. Missions (`controller:`),
`uktool config`, `uktool calibrate` and the parameter backup files (uktool.device.backup) all
speak real units and go through this module. Pure functions only; nothing here talks to a device.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from uktool.errors import InputError
from uktool.wire import generated as g

Q16_ONE = 65536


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
    names: dict[str, int] = field(default_factory=dict)  # symbolic values (driver: l298n, ...)

    @property
    def q16(self) -> bool:
        """True when the raw value is the real value × 65536."""
        return self.format == "Q16.16"

    # The real value of a raw value (float for Q16.16, int otherwise).
    def to_real(self, raw: int) -> float | int:
        return raw / Q16_ONE if self.q16 else int(raw)

    # The symbolic name of a raw value, or None (no names, or a value without one).
    def name_of(self, raw: int) -> str | None:
        return next((n for n, v in self.names.items() if v == raw), None)

    # The raw value of a real value, checked; errors name `source` and `field`.
    def to_raw(self, value: object, source: str, field: str) -> int:  # refuses non-numbers
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise InputError(  # reprlib: a bounded excerpt of any value
                source, field, f"must be a finite number in {self.unit}, got {reprlib.repr(value)}"
            )
        if not self.to_real(self.raw_min) - 1 <= value <= self.to_real(self.raw_max) + 1:
            raise InputError(source, field, f"must be in {self.range_text()}, got {value:g}")
        if self.q16:  # (in range: 1e308 * 65536 would be inf, which round() refuses)
            raw = round(value * Q16_ONE)
        elif float(value).is_integer():
            raw = int(value)
        else:
            raise InputError(source, field, f"must be a whole number of {self.unit}, got {value:g}")
        if not self.raw_min <= raw <= self.raw_max:
            raise InputError(source, field, f"must be in {self.range_text()}, got {value:g}")
        return raw

    # "[0, 256] PWM per (count/tick)": the allowed range in real units (or the names).
    def range_text(self) -> str:
        if self.names:
            return "one of " + ", ".join(f"{n} ({v})" for n, v in self.names.items())
        lo, hi = self.to_real(self.raw_min), self.to_real(self.raw_max)
        return f"[{lo:g}, {hi:g}] {self.unit}"

    # A raw value for people: "8 PWM per (count/tick)", or "tb6612fng (1)" for a named one.
    def describe(self, raw: int) -> str:
        name = self.name_of(raw)
        if name is not None:
            return f"{name} ({raw})"
        return f"{self.to_real(raw):g} {self.unit}".rstrip()


SPECS: dict[str, ParamSpec] = {
    p[1]: replace(ParamSpec(*p), names=dict(g.PARAM_VALUES.get(p[1], {}))) for p in g.PARAMS
}


# The definition of parameter `name`; an unknown name is an InputError listing the known ones.
def spec(name: str, source: str = "parameter", field: str | None = None) -> ParamSpec:
    try:
        return SPECS[name]
    except KeyError:
        raise InputError(
            source,
            field if field is not None else name,
            f"unknown device parameter (known: {', '.join(SPECS)})",
        ) from None


# Parse a value typed on the command line ("8", "0.5", "1e-2", or a name such as "tb6612fng"
# for a parameter with symbolic values) into real units.
def parse_value(name: str, text: str, source: str = "command line") -> float:
    names = spec(name, source).names
    if text in names:
        return float(names[text])
    try:
        value = float(text)
    except ValueError:
        want = f"one of {', '.join(names)}" if names else f"a number in {spec(name).unit}"
        raise InputError(source, name, f"expected {want}, got {text!r}") from None
    if not math.isfinite(value):
        raise InputError(source, name, f"expected a finite number, got {text!r}")
    return value


# Mission-style `controller:` values (real units, by name) as raw device values, all checked.
def controller_to_raw(
    values: Mapping[str, object], source: str, prefix: str = "controller"
) -> dict[str, int]:
    out: dict[str, int] = {}
    for name, value in values.items():
        field = f"{prefix}.{name}" if prefix else name
        out[name] = spec(name, source, field).to_raw(value, source, field)
    return out


# Raw device values as real units by name (the inverse of controller_to_raw).
def raw_to_real(raw: dict[str, int]) -> dict[str, float | int]:
    return {name: spec(name).to_real(value) for name, value in raw.items()}
