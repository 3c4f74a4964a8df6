"""Options of the Python simulated device, from an `emu://` URL or from `uktool emulate` flags.

    emu://[name][?option=value&...]

`name` selects the state file (emu-<name>.json), so several emulated robots can coexist. Every
option is listed in OPTION_HELP; an unknown option or a bad value is an InputError naming the URL,
the option and the value.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from urllib.parse import parse_qsl, urlsplit

from uktool.errors import InputError
from uktool.sim.plant import PlantParams
from uktool.sim.wiring import parse_wiring

OPTION_HELP: dict[str, str] = {
    "board": "uno (default), nano or mega: capacities and period reported by HELLO",
    "realtime": "1 (default): simulated time follows the wall clock; 0: as fast as the host reads",
    "state": "file that keeps the stored table and parameters (none: keep them in memory only)",
    "seed": "seed of the line-noise generator (integer, default 0)",
    "noise": "probability that a byte on the line has one bit flipped (0..1, default 0)",
    "baud": "line rate in bit/s used to pace bytes (default 115200, 8N1)",
    "mismatch": "gain mismatch m: left motor gain × (1 + m), right × (1 − m)",
    "mismatch_left": "left motor gain mismatch (overrides mismatch for the left wheel)",
    "mismatch_right": "right motor gain mismatch (overrides mismatch for the right wheel)",
    "gain": "motor gain, rad/s of wheel rate per unit duty above the dead band",
    "tau": "motor time constant, s",
    "deadband": "motor dead band, duty (0..1)",
    "friction": "Coulomb friction as the wheel rate it removes, rad/s",
    "wheel_radius": "wheel radius, m",
    "track_width": "distance between the wheels, m",
    "counts_per_rev": "encoder counts per wheel revolution (x4 quadrature edges)",
    "block": "left, right or both: that wheel is blocked (stall), from block_at on",
    "block_at": "simulated time in s since power-up at which the blocked wheel stops (default 0)",
    "wiring": "comma list of wiring faults: motors_swapped, encoders_swapped, "
    "left_motor_inverted, right_motor_inverted, left_encoder_inverted, right_encoder_inverted, "
    "left_encoder_no_a, left_encoder_no_b, right_encoder_no_a, right_encoder_no_b, "
    "no_motor_power (docs/emulators.md)",
    "eeprom_ms": "time to write one EEPROM byte, ms (default 3.3 as on an ATmega; 0 = instant)",
    "plant_step": "tick (default): one exact plant step per control tick; fine: 100 µs steps",
    "world": "world file: the true robot and floor (physics mujoco or ideal, docs/emulators.md)",
    "truth": "truth CSV to write: true pose and wheel slip at every control tick of each run",
}

BOARDS = ("uno", "nano", "mega")


@dataclass(frozen=True)
class EmuOptions:
    """Everything that configures one simulated device."""

    name: str = "default"
    board: str = "uno"
    realtime: bool = True
    state: str | None = None  # None: $UKTOOL_EMU_STATE or the cache file
    seed: int = 0
    noise: float = 0.0
    baud: int = 115200
    plant: PlantParams = field(default_factory=PlantParams)
    plant_step: str = "tick"
    eeprom_ms: float = 3.3
    world: str | None = None  # world file; None: the ideal plant of `plant`
    truth: str | None = None  # truth CSV path


# Parse a number option, raising InputError naming the source, the option and the value.
def _number(source: str, key: str, text: str, kind: type = float) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise InputError(source, key, f"expected a {kind.__name__}, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise InputError(source, key, f"expected a finite number, got {text!r}")
    return value


# Parse a 0/1 (or true/false, yes/no) option.
def _flag(source: str, key: str, text: str) -> bool:
    low = text.strip().lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise InputError(source, key, f"expected 0 or 1, got {text!r}")


# Build options from (key, value) pairs; `source` names the URL or flags in errors.
def options_from_pairs(
    pairs: list[tuple[str, str]], name: str = "default", source: str = "emu://"
) -> EmuOptions:
    opts = EmuOptions(name=name or "default")
    plant: dict[str, object] = {}
    mismatch = [0.0, 0.0]
    block, block_at = "", 0.0
    for raw_key, text in pairs:
        key = raw_key.strip().lower().replace("-", "_")
        if key not in OPTION_HELP:
            raise InputError(source, key, f"unknown option (known: {', '.join(OPTION_HELP)})")
        if key == "board":
            if text not in BOARDS:
                raise InputError(source, key, f"expected one of {', '.join(BOARDS)}, got {text!r}")
            opts = replace(opts, board=text)
        elif key == "realtime":
            opts = replace(opts, realtime=_flag(source, key, text))
        elif key == "state":
            opts = replace(opts, state=text)
        elif key == "seed":
            opts = replace(opts, seed=int(_number(source, key, text, int)))
        elif key == "noise":
            opts = replace(opts, noise=_probability(source, key, text))
        elif key == "baud":
            baud = int(_number(source, key, text, int))
            if not 300 <= baud <= 4_000_000:
                raise InputError(source, key, f"expected 300..4000000 bit/s, got {text!r}")
            opts = replace(opts, baud=baud)
        elif key == "mismatch":
            m = _number(source, key, text)
            mismatch = [m, -m]
        elif key in ("mismatch_left", "mismatch_right"):
            mismatch[0 if key.endswith("left") else 1] = _number(source, key, text)
        elif key == "block":
            if text not in ("left", "right", "both"):
                raise InputError(source, key, f"expected left, right or both, got {text!r}")
            block = text
        elif key == "block_at":
            block_at = _number(source, key, text)
            if block_at < 0:
                raise InputError(source, key, f"expected a time >= 0 s, got {text!r}")
        elif key == "wiring":
            plant["wiring"] = parse_wiring(source, key, text)
        elif key == "eeprom_ms":
            ms = _number(source, key, text)
            if not 0.0 <= ms <= 100.0:
                raise InputError(source, key, f"expected 0..100 ms, got {text!r}")
            opts = replace(opts, eeprom_ms=ms)
        elif key in ("world", "truth"):
            if not text:
                raise InputError(source, key, "expected a file path, got ''")
            opts = replace(opts, world=text) if key == "world" else replace(opts, truth=text)
        elif key == "plant_step":
            if text not in ("tick", "fine"):
                raise InputError(source, key, f"expected tick or fine, got {text!r}")
            opts = replace(opts, plant_step=text)
        else:
            plant[_PLANT_FIELDS[key]] = _number(
                source, key, text, int if key == "counts_per_rev" else float
            )
    for i, m in enumerate(mismatch):
        if not m > -1:
            side = ("mismatch_left", "mismatch_right")[i]
            raise InputError(source, side, f"must make the gain positive (> -1), got {m!r}")
    plant["gain_mismatch"] = (mismatch[0], mismatch[1])
    plant["block_at_s"] = (
        block_at if block in ("left", "both") else None,
        block_at if block in ("right", "both") else None,
    )
    params = replace(opts.plant, **plant)  # type: ignore[arg-type]
    try:
        params.validate(source)
    except InputError as exc:  # name the option the user wrote, not the plant's field
        option = next((k for k, v in _PLANT_FIELDS.items() if v == exc.field), exc.field)
        raise InputError(source, option, exc.problem) from None
    return replace(opts, plant=params)


_PLANT_FIELDS = {
    "gain": "gain_radps_per_duty",
    "tau": "time_constant_s",
    "deadband": "deadband_duty",
    "friction": "friction_radps",
    "wheel_radius": "wheel_radius_m",
    "track_width": "track_width_m",
    "counts_per_rev": "counts_per_rev",
}


# A probability in [0, 1].
def _probability(source: str, key: str, text: str) -> float:
    p = _number(source, key, text)
    if not 0.0 <= p <= 1.0:
        raise InputError(source, key, f"expected a probability 0..1, got {text!r}")
    return p


# Parse `emu://[name][?options]` into options.
def parse_url(url: str) -> EmuOptions:
    parts = urlsplit(url)
    if parts.scheme.lower() != "emu":
        raise InputError(url, "", "not an emu:// URL")
    name = (parts.netloc + parts.path).strip("/") or "default"
    if not all(c.isalnum() or c in "-_." for c in name):
        raise InputError(url, "name", f"use letters, digits, '-', '_' or '.', got {name!r}")
    pairs = parse_qsl(parts.query, keep_blank_values=True, strict_parsing=False)
    return options_from_pairs(pairs, name=name, source=url)
