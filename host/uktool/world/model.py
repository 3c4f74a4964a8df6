"""The world file: the true robot and floor, as deviations from the nominal robot.

    physics: mujoco            # or ideal: today's plant with the world's geometry and motors
    mission: ../examples/circle.yaml   # optional: the nominal robot is this mission's
    seed: 0
    wheel_radius: {left: 0.0325, right: 0.03315}   # true radii, m (default: nominal)
    track_width: 0.2                                # true wheel spacing, m
    motor_gain: {left: 1.2, right: 0.8}             # factor on the nominal motor gain

Every per-wheel key takes one number for both wheels or `{left: .., right: ..}`. The full list
of keys, their units, defaults and ranges is KEYS below and docs/emulators.md. Values are checked
here: an unknown key, a wrong type or a value out of range is an InputError naming the file, the
key and the value. Pure data and parsing; the MuJoCo model is mjcf.py's.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from uktool.errors import InputError

PHYSICS = ("mujoco", "ideal")
SIDES = ("left", "right")
# Largest world file read (a world is a few hundred bytes).
MAX_WORLD_BYTES = 64 * 1024


@dataclass(frozen=True)
class Nominal:
    """The nominal robot the world deviates from (the mission's, or the emulator's plant)."""

    wheel_radius_m: float
    track_width_m: float
    counts_per_rev: int
    gain_radps_per_duty: float
    time_constant_s: float
    deadband_duty: float
    friction_radps: float
    mass_kg: float = 1.0
    yaw_inertia_kgm2: float = 0.01
    wheel_inertia_kgm2: float = 2e-5


@dataclass(frozen=True)
class Patch:
    """A low-friction rectangle of floor, in the start frame (x, y ranges in m)."""

    x_m: tuple[float, float]
    y_m: tuple[float, float]
    friction: float


@dataclass(frozen=True)
class World:
    """The true robot and floor; index 0 = left wheel, 1 = right."""

    source: str
    physics: str
    seed: int
    wheel_radius_m: tuple[float, float]
    track_width_m: float
    motor_gain: tuple[float, float]  # factor on the nominal gain (rad/s per unit duty)
    gain_radps_per_duty: float  # nominal gain
    time_constant_s: tuple[float, float]
    deadband_duty: tuple[float, float]
    friction_radps: tuple[float, float]  # Coulomb friction as the steady-state rate it removes
    counts_per_rev: int
    encoder_polarity: tuple[int, int]  # +1, or -1 for an encoder wired backwards
    mass_kg: float  # whole robot, wheels included
    yaw_inertia_kgm2: float  # whole robot about the vertical through the axle midpoint
    wheel_mass_kg: float
    wheel_inertia_kgm2: float  # each wheel about its axle
    com_offset_m: tuple[float, float]  # centre of mass from the axle midpoint (forward, left)
    casters_m: tuple[tuple[float, float], ...]  # caster ball positions (forward, left)
    caster_radius_m: float
    tyre_friction: float
    patches: tuple[Patch, ...]
    timestep_s: float
    contact_timeconst_s: float  # MuJoCo solref time constant of every contact

    # The nominal world: every true value equal to the nominal robot's (MuJoCo physics).
    @classmethod
    def nominal(cls, n: Nominal, physics: str = "mujoco", source: str = "nominal") -> World:
        return cls(
            source=source,
            physics=physics,
            seed=0,
            wheel_radius_m=(n.wheel_radius_m, n.wheel_radius_m),
            track_width_m=n.track_width_m,
            motor_gain=(1.0, 1.0),
            gain_radps_per_duty=n.gain_radps_per_duty,
            time_constant_s=(n.time_constant_s, n.time_constant_s),
            deadband_duty=(n.deadband_duty, n.deadband_duty),
            friction_radps=(n.friction_radps, n.friction_radps),
            counts_per_rev=n.counts_per_rev,
            encoder_polarity=(1, 1),
            mass_kg=n.mass_kg,
            yaw_inertia_kgm2=n.yaw_inertia_kgm2,
            wheel_mass_kg=0.04,
            wheel_inertia_kgm2=n.wheel_inertia_kgm2,
            com_offset_m=(0.0, 0.0),
            casters_m=((-0.4 * n.track_width_m, 0.0),),
            caster_radius_m=0.4 * n.wheel_radius_m,
            tyre_friction=1.0,
            patches=(),
            timestep_s=0.001,
            contact_timeconst_s=0.002,
        )


# key -> (field, kind, per_wheel, (min, max) or None, doc with unit)
KEYS: dict[str, tuple[str, str, bool, tuple[float, float] | None, str]] = {
    "wheel_radius": ("wheel_radius_m", "float", True, (0.005, 0.5), "true wheel radius, m"),
    "track_width": ("track_width_m", "float", False, (0.02, 2.0), "true wheel spacing, m"),
    "motor_gain": ("motor_gain", "float", True, (0.05, 5.0), "factor on the nominal motor gain"),
    "motor_time_constant": (
        "time_constant_s",
        "float",
        True,
        (0.001, 2.0),
        "motor time constant with the robot's load, s",
    ),
    "motor_deadband": ("deadband_duty", "float", True, (0.0, 0.9), "motor dead band, duty"),
    "motor_friction": (
        "friction_radps",
        "float",
        True,
        (0.0, 100.0),
        "Coulomb friction as the wheel rate it removes, rad/s",
    ),
    "counts_per_rev": ("counts_per_rev", "int", False, (1, 1_000_000), "true encoder counts/rev"),
    "encoder_polarity": (
        "encoder_polarity",
        "int",
        True,
        None,
        "+1, or -1 for an encoder wired backwards",
    ),
    "mass": ("mass_kg", "float", False, (0.05, 100.0), "whole robot, kg"),
    "yaw_inertia": (
        "yaw_inertia_kgm2",
        "float",
        False,
        (1e-5, 100.0),
        "whole robot about the vertical through the axle midpoint, kg m^2",
    ),
    "wheel_mass": ("wheel_mass_kg", "float", False, (0.001, 10.0), "each wheel, kg"),
    "wheel_inertia": (
        "wheel_inertia_kgm2",
        "float",
        False,
        (1e-8, 1.0),
        "each wheel about its axle, kg m^2",
    ),
    "tyre_friction": (
        "tyre_friction",
        "float",
        False,
        (0.01, 5.0),
        "tyre-floor friction coefficient",
    ),
    "caster_radius": ("caster_radius_m", "float", False, (0.001, 0.2), "caster ball radius, m"),
    "timestep": ("timestep_s", "float", False, (1e-4, 0.005), "physics step, s"),
    "contact_timeconst": (
        "contact_timeconst_s",
        "float",
        False,
        (0.002, 0.1),
        "contact stiffness as a time constant, s (MuJoCo solref)",
    ),
}
OTHER_KEYS = (
    "physics",
    "mission",
    "seed",
    "com_offset",
    "casters",
    "patches",
    "random_patches",
)


# Read and check a world file; `nominal` supplies every value the file leaves out (a `mission:`
# key in the file replaces the geometry and mass properties by that mission's robot's).
def load_world(path: str | Path, nominal: Nominal) -> World:
    p = Path(path)
    src = str(path)
    try:
        if p.stat().st_size > MAX_WORLD_BYTES:
            raise InputError(src, "file", f"larger than {MAX_WORLD_BYTES} bytes")
        doc = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise InputError(src, "file", f"cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "file"
        raise InputError(src, where, "not valid YAML") from None
    if not isinstance(doc, dict):
        raise InputError(src, "file", "must be a mapping of world keys")
    return world_from_doc(doc, nominal, src, p.parent)


# A world from its parsed document (keys checked); `base` resolves a relative `mission:` path.
def world_from_doc(doc: dict[str, Any], nominal: Nominal, src: str, base: Path) -> World:
    for key in doc:
        if key not in KEYS and key not in OTHER_KEYS:
            known = ", ".join([*OTHER_KEYS, *KEYS])
            raise InputError(src, str(key), f"unknown key (known: {known})")
    physics = doc.get("physics")
    if physics not in PHYSICS:
        raise InputError(src, "physics", f"must be mujoco or ideal, got {physics!r}")
    if "mission" in doc:
        nominal = _mission_nominal(doc["mission"], nominal, src, base)
    world = replace(World.nominal(nominal, physics, src), seed=_seed(doc, src))
    changes: dict[str, Any] = {}
    for key, (fname, kind, per_wheel, bounds, _doc) in KEYS.items():
        if key in doc:
            changes[fname] = _value(src, key, doc[key], kind, per_wheel, bounds)
    world = replace(world, **changes)
    if "com_offset" in doc:
        world = replace(world, com_offset_m=_pair(src, "com_offset", doc["com_offset"], 0.2))
    if "casters" in doc:
        world = replace(world, casters_m=_casters(src, doc["casters"]))
    patches = _patches(src, doc.get("patches", []))
    if "random_patches" in doc:
        patches += _random_patches(src, doc["random_patches"], world.seed)
    world = replace(world, patches=patches)
    _check_whole(world, src)
    return world


# The nominal robot of the mission named by `mission:` (geometry and mass properties).
def _mission_nominal(value: Any, nominal: Nominal, src: str, base: Path) -> Nominal:
    from uktool.mission.load import load_mission

    if not isinstance(value, str) or not value:
        raise InputError(src, "mission", f"must be a mission file path, got {value!r}")
    path = Path(value) if Path(value).is_absolute() else base / value
    robot = load_mission(path).robot
    return replace(
        nominal,
        wheel_radius_m=robot.wheel_radius_m,
        track_width_m=robot.track_width_m,
        counts_per_rev=robot.counts_per_rev,
        mass_kg=robot.mass_kg,
        yaw_inertia_kgm2=robot.inertia_kgm2,
        wheel_inertia_kgm2=robot.wheel_inertia_kgm2,
    )


# The integer seed (default 0).
def _seed(doc: dict[str, Any], src: str) -> int:
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise InputError(src, "seed", f"must be an integer 0..2^32-1, got {seed!r}")
    return seed


# One checked number of `kind` within `bounds`.
def _number(src: str, key: str, value: Any, kind: str, bounds: tuple[float, float] | None) -> Any:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(src, key, f"must be a number, got {value!r}")
    if kind == "int":
        if value != int(value):
            raise InputError(src, key, f"must be an integer, got {value!r}")
        value = int(value)
    value_f = float(value)
    if not math.isfinite(value_f):
        raise InputError(src, key, f"must be finite, got {value!r}")
    if bounds is not None and not bounds[0] <= value_f <= bounds[1]:
        raise InputError(src, key, f"must be in [{bounds[0]:g}, {bounds[1]:g}], got {value!r}")
    return value if kind == "int" else value_f


# A key's value: one number, or per wheel a number or {left, right}.
def _value(
    src: str, key: str, value: Any, kind: str, per_wheel: bool, bounds: tuple[float, float] | None
) -> Any:
    if key == "encoder_polarity":
        both = _sides(src, key, value)
        for side, v in zip(SIDES, both, strict=True):
            if v not in (1, -1) or isinstance(v, bool):
                raise InputError(src, f"{key}.{side}", f"must be 1 or -1, got {v!r}")
        return (int(both[0]), int(both[1]))
    if not per_wheel:
        return _number(src, key, value, kind, bounds)
    both = _sides(src, key, value)
    return tuple(
        _number(src, f"{key}.{side}", v, kind, bounds) for side, v in zip(SIDES, both, strict=True)
    )


# Per-wheel values: a number for both wheels, or a mapping with exactly left and right.
def _sides(src: str, key: str, value: Any) -> tuple[Any, Any]:
    if not isinstance(value, dict):
        return (value, value)
    extra = set(value) - set(SIDES)
    if extra or set(value) != set(SIDES):
        raise InputError(src, key, f"must be a number or {{left: .., right: ..}}, got {value!r}")
    return (value["left"], value["right"])


# An (x, y) pair of lengths within ±limit metres.
def _pair(src: str, key: str, value: Any, limit: float) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise InputError(src, key, f"must be [x, y] in m, got {value!r}")
    x, y = (_number(src, key, v, "float", (-limit, limit)) for v in value)
    return (x, y)


# Caster positions: a list of [x, y] (forward, left) from the axle midpoint.
def _casters(src: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or not 1 <= len(value) <= 4:
        raise InputError(src, "casters", f"must be a list of 1 to 4 [x, y] in m, got {value!r}")
    out = tuple(_pair(src, f"casters[{i}]", v, 1.0) for i, v in enumerate(value))
    for i, (x, _y) in enumerate(out):
        if abs(x) < 0.01:
            raise InputError(src, f"casters[{i}]", f"must be off the axle (|x| >= 0.01 m), got {x}")
    return out


# Low-friction patches: a list of {x: [x0, x1], y: [y0, y1], friction: mu}.
def _patches(src: str, value: Any) -> tuple[Patch, ...]:
    if not isinstance(value, list) or len(value) > 32:
        raise InputError(src, "patches", f"must be a list of at most 32 patches, got {value!r}")
    out = []
    for i, raw in enumerate(value):
        key = f"patches[{i}]"
        if not isinstance(raw, dict) or set(raw) != {"x", "y", "friction"}:
            raise InputError(src, key, f"needs x: [x0, x1], y: [y0, y1], friction, got {raw!r}")
        x = _pair(src, f"{key}.x", raw["x"], 100.0)
        y = _pair(src, f"{key}.y", raw["y"], 100.0)
        if not (x[0] < x[1] and y[0] < y[1]):
            raise InputError(src, key, f"needs x0 < x1 and y0 < y1, got x {x}, y {y}")
        mu = _number(src, f"{key}.friction", raw["friction"], "float", (0.0, 5.0))
        out.append(Patch(x, y, mu))
    return tuple(out)


# Patches drawn from the seed: {count, size, friction, area: half-width of the square, m}.
def _random_patches(src: str, value: Any, seed: int) -> tuple[Patch, ...]:
    key = "random_patches"
    if not isinstance(value, dict) or set(value) != {"count", "size", "friction", "area"}:
        raise InputError(src, key, f"needs count, size, friction and area, got {value!r}")
    count = _number(src, f"{key}.count", value["count"], "int", (0, 32))
    size = _number(src, f"{key}.size", value["size"], "float", (0.01, 10.0))
    mu = _number(src, f"{key}.friction", value["friction"], "float", (0.0, 5.0))
    area = _number(src, f"{key}.area", value["area"], "float", (0.01, 100.0))
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        cx, cy = rng.uniform(-area, area), rng.uniform(-area, area)
        out.append(Patch((cx - size / 2, cx + size / 2), (cy - size / 2, cy + size / 2), mu))
    return tuple(out)


# Checks across keys: the wheels carry the mass, the casters fit under the chassis.
def _check_whole(w: World, src: str) -> None:
    if 2 * w.wheel_mass_kg >= w.mass_kg:
        raise InputError(src, "wheel_mass", f"two wheels must weigh less than mass {w.mass_kg} kg")
    if w.caster_radius_m >= min(w.wheel_radius_m):
        raise InputError(
            src, "caster_radius", f"must be below the wheel radius, got {w.caster_radius_m}"
        )
    if w.contact_timeconst_s < 2 * w.timestep_s:
        raise InputError(
            src,
            "contact_timeconst",
            f"must be at least twice the timestep ({2 * w.timestep_s:g} s) to stay stable, "
            f"got {w.contact_timeconst_s:g}",
        )
    if w.physics == "ideal":
        for key, pair in (
            ("wheel_radius", w.wheel_radius_m),
            ("motor_time_constant", w.time_constant_s),
            ("motor_deadband", w.deadband_duty),
            ("motor_friction", w.friction_radps),
        ):
            if pair[0] != pair[1]:
                raise InputError(
                    src, key, f"the ideal plant has one value for both wheels, got {pair}"
                )
        if w.patches or w.encoder_polarity != (1, 1):
            raise InputError(src, "physics", "patches and encoder_polarity need physics: mujoco")
