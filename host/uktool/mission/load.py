"""Mission files (YAML) → a validated, typed, frozen `Mission`.

Every problem is raised as InputError(file, field.path, "problem, got value"); the format is
documented field by field in docs/mission-format.md.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any, Literal, NoReturn, overload

from uktool.errors import InputError
from uktool.mission.model import (
    CLOSED_KINDS,
    MAX_DURATION_S,
    MAX_SAMPLES,
    MAX_TICKS,
    MAX_WAYPOINTS,
    MODELS,
    PATH_KINDS,
    SOLVER_METHODS,
    Control,
    InitialState,
    Mission,
    PathSpec,
    Robot,
    Solver,
    Speed,
    Table,
)
from uktool.mission.robot import read_robot_file
from uktool.mission.source import parse_yaml, read_bytes, show
from uktool.wire.params import SPECS, controller_to_raw

NAME_LIMIT = 200  # characters of a mission name (it goes into run logs and reports)
# Numbers a table header holds (protocol/trajectory.md §2): track width and wheel radius as u32
# micrometres (>= 1 after rounding), the control period as u32 µs in 100..1,000,000. The encoder
# resolution is the device parameter's range (a u16 in the header too).
UM_RANGE_M = (1e-6, (2**32 - 1) / 1e6)
CONTROL_RATE_RANGE_HZ = (1.0, 10_000.0)
DEFAULT_SAMPLE_RATE_HZ = 100.0  # profile samples per second unless the control rate is higher
CPR_SPEC = SPECS["counts_per_rev"]
# The largest magnitude of any number in these units: far beyond any robot (a path 1,000 km
# across, 100 m/s), small enough that planning stays finite (1e308 overflows the path and speed
# arithmetic) and float steps stay far below a count.
UNIT_LIMITS = {"m": 1e6, "rad": 1e6, "m/s": 100.0, "m/s^2": 1000.0, "kg": 1e6, "kg·m²": 1e6}


class _Section:
    """A mapping being read: remembers the file and the field path for error messages."""

    def __init__(self, source: str, prefix: str, data: Any) -> None:
        self.source, self.prefix = source, prefix
        if not isinstance(data, dict):
            self.fail("", f"must be a mapping, got {show(data)}")
        self.data: dict[Any, Any] = data
        self.used: set[str] = set()

    # Raise an InputError for a key of this section.
    def fail(self, key: str, problem: str) -> NoReturn:
        name = ".".join(p for p in (self.prefix, key) if p) or "(top level)"
        raise InputError(self.source, name, problem)

    # The raw value of a key (marked as used), or `default` when absent.
    def raw(self, key: str, default: Any = None, required: bool = False) -> Any:
        self.used.add(key)
        if key not in self.data or self.data[key] is None:
            if required:
                self.fail(key, "is required")
            return default
        return self.data[key]

    # A real number with bounds; unit is for the message. None only when absent and not required
    # and there is no default.
    @overload
    def number(
        self,
        key: str,
        default: float,
        unit: str = "",
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        required: bool = False,
    ) -> float: ...
    @overload
    def number(
        self,
        key: str,
        default: None = None,
        unit: str = "",
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        *,
        required: Literal[True],
    ) -> float: ...
    @overload
    def number(
        self,
        key: str,
        default: None = None,
        unit: str = "",
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        required: bool = False,
    ) -> float | None: ...
    def number(
        self,
        key: str,
        default: float | None = None,
        unit: str = "",
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        required: bool = False,
    ) -> float | None:
        value = self.raw(key, default, required)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(
                key,
                f"must be a number{' in ' + unit if unit else ''}, got {show(value)}"
                f"{_number_hint(value)}",
            )
        value = _as_float(value)
        within = UNIT_LIMITS.get(unit)
        if not math.isfinite(value):
            allowed = [
                f"> {gt:g}" if gt is not None else "",
                f">= {ge:g}" if ge is not None else "",
            ]
            allowed += [f"<= {le:g}" if le is not None else ""]
            allowed += [f"within ±{within:g}" if within is not None else ""]
            text = " and ".join(a for a in allowed if a)
            self.fail(
                key,
                f"must be a finite number{' ' + text if text else ''}{_unit(unit)}, got {value}",
            )
        if within is not None and abs(value) > within:
            self.fail(key, f"must be within ±{within:g}{_unit(unit)}, got {value:g}")
        if gt is not None and not value > gt:
            self.fail(key, f"must be > {gt:g}{_unit(unit)}, got {value:g}")
        if ge is not None and not value >= ge:
            self.fail(key, f"must be >= {ge:g}{_unit(unit)}, got {value:g}")
        if le is not None and not value <= le:
            self.fail(key, f"must be <= {le:g}{_unit(unit)}, got {value:g}")
        return value

    # An integer of at least `minimum` (and at most `maximum`; `why` says where that comes from).
    def integer(
        self, key: str, default: int, minimum: int = 1, maximum: int | None = None, why: str = ""
    ) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(key, f"must be an integer >= {minimum}, got {show(value)}")
        if maximum is not None and value > maximum:
            self.fail(key, f"must be an integer in [{minimum}, {maximum}]{why}, got {show(value)}")
        return value

    # A length that a table header stores in whole micrometres as a u32 (trajectory.md §2).
    def micrometres(self, key, default=None, required=False):
        value = self.number(key, default, unit="m", gt=0, required=required)
        if value is not None and not UM_RANGE_M[0] <= value <= UM_RANGE_M[1]:
            self.fail(
                key,
                f"must be in [{UM_RANGE_M[0]:g}, {UM_RANGE_M[1]:.10g}] m (the table stores it in "
                f"whole µm as a u32), got {value:g}",
            )
        return value

    # One of a fixed set of words.
    def choice(self, key: str, options: tuple[str, ...], default: str | None = None) -> str:
        value = self.raw(key, default, required=default is None)
        if value not in options:
            self.fail(key, f"must be one of {', '.join(options)}, got {show(value)}")
        return value

    # A true/false flag.
    def flag(self, key: str, default: bool) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {show(value)}")
        return value

    # A list of `length` numbers (any length when length is None), each within ±`within`; None
    # only when absent and not required and there is no default.
    @overload
    def vector(
        self,
        key: str,
        default: tuple[float, ...],
        length: int | None = None,
        unit: str = "",
        required: bool = False,
        within: float | None = None,
    ) -> tuple[float, ...]: ...
    @overload
    def vector(
        self,
        key: str,
        default: None = None,
        length: int | None = None,
        unit: str = "",
        *,
        required: Literal[True],
        within: float | None = None,
    ) -> tuple[float, ...]: ...
    def vector(
        self,
        key: str,
        default: tuple[float, ...] | None = None,
        length: int | None = None,
        unit: str = "",
        required: bool = False,
        within: float | None = None,
    ) -> tuple[float, ...] | None:
        value = self.raw(key, default, required)
        if value is None:
            return None
        ok = isinstance(value, list | tuple) and (length is None or len(value) == length)
        if not ok or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
            what = f"a list of {length} numbers" if length else "a list of numbers"
            self.fail(key, f"must be {what}{_unit(unit)}, got {show(value)}")
        within = within if within is not None else UNIT_LIMITS.get(unit)
        finite = all(math.isfinite(_as_float(v)) for v in value)
        if not finite or (within is not None and any(abs(v) > within for v in value)):
            limit = f" within ±{within:g}{_unit(unit)}" if within is not None else ""
            self.fail(key, f"must be finite numbers{limit}, got {show(value)}")
        return tuple(float(v) for v in value)

    # Two numbers (a point, a pair of masses): `default` when absent, required when it is None.
    def pair(self, key: str, default: tuple[float, float] | None, unit: str) -> tuple[float, float]:
        if default is None:
            x, y = self.vector(key, length=2, unit=unit, required=True)
        else:
            x, y = self.vector(key, default, 2, unit)
        return x, y

    # A nested section.
    def section(self, key: str, required: bool = False) -> _Section:
        value = self.raw(key, {} if not required else None, required)
        return _Section(self.source, ".".join(p for p in (self.prefix, key) if p), value)

    # Reject keys that were never read.
    def finish(self) -> None:
        for key in self.data:
            if key not in self.used:
                self.fail(str(key), f"unknown field (value {show(self.data[key])})")


# Why a number-looking text is text: YAML 1.1 (PyYAML) reads 1e9 or 1.0e9 as a string, since
# its floats need a dot and a signed exponent.
def _number_hint(value: Any) -> str:
    if not isinstance(value, str):
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    return (
        " (YAML reads an exponent as text unless the number has a dot and a signed exponent,"
        " e.g. 1.0e+9)"
    )


# A YAML number as a float (an integer too large for one becomes ±inf, refused as not finite).
def _as_float(value: int | float) -> float:
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


# " m" style suffix for messages.
def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


# The robot's `wheel_radius`: one number for both wheels, or `{left: M, right: M}` (the effective
# radii a calibration writes; wheel_radius_m is then their mean). Robot keyword arguments.
def _wheel_radii(sec: _Section) -> dict[str, float]:
    if not isinstance(sec.data.get("wheel_radius"), dict):
        return {"wheel_radius_m": sec.micrometres("wheel_radius", 0.0325)}
    radii = sec.section("wheel_radius")
    left = radii.micrometres("left", required=True)
    right = radii.micrometres("right", required=True)
    radii.finish()
    if not 0.5 <= right / left <= 2.0:
        radii.fail("right", f"is {right / left:.3g} times the left radius (allowed 0.5..2)")
    return {
        "wheel_radius_m": (left + right) / 2,
        "wheel_radius_left_m": left,
        "wheel_radius_right_m": right,
    }


# Read the `robot` section.
def _robot(sec: _Section) -> Robot:
    model = sec.choice("model", MODELS)
    common: dict[str, Any] = dict(  # the keyword arguments both robot models take
        model=model,
        track_width_m=sec.micrometres("track_width", required=True),
        **_wheel_radii(sec),
        counts_per_rev=sec.integer(
            "counts_per_rev",
            1440,
            CPR_SPEC.raw_min,
            CPR_SPEC.raw_max,
            " (the device parameter and the table's u16)",
        ),
        max_wheel_speed_mps=sec.number("max_wheel_speed", 0.5, unit="m/s", gt=0),
        max_wheel_accel_mps2=sec.number("max_wheel_accel", 1.0, unit="m/s^2", gt=0),
    )
    if model == "paper":
        masses = sec.pair("masses", (1.25, 1.25), "kg")
        inertias = sec.pair("inertias", (0.3125, 0.3125), "kg·m²")
        if min(masses) <= 0:
            sec.fail("masses", f"must be > 0 kg, got {list(masses)}")
        if min(inertias) < 0:
            sec.fail("inertias", f"must be >= 0 kg·m², got {list(inertias)}")
        robot = Robot(
            **common,
            masses_kg=masses,
            inertias_kgm2=inertias,
            wheel1=sec.choice("wheel1", ("right", "left"), "right"),
        )
    else:
        robot = Robot(
            **common,
            mass_kg=sec.number("mass", 1.0, unit="kg", gt=0),
            inertia_kgm2=sec.number("inertia", 0.01, unit="kg·m²", gt=0),
            wheel_inertia_kgm2=sec.number("wheel_inertia", 2e-5, unit="kg·m²", gt=0),
        )
    sec.finish()
    return robot


# Read the `path` section.
def _path(sec: _Section) -> PathSpec:
    kind = sec.choice("kind", PATH_KINDS)
    placed: dict[str, Any] = {}  # keyword arguments of the closed and rotatable kinds
    if kind in CLOSED_KINDS:
        placed = dict(
            centre_m=sec.pair("centre", (0.0, 0.0), "m"),
            direction=sec.choice("direction", ("ccw", "cw"), "ccw"),
        )
    if kind in ("ellipse", "figure_eight"):
        placed["rotation_rad"] = sec.number("rotation", 0.0, unit="rad")
    if kind in ("circle", "ellipse"):
        placed["start_angle_rad"] = sec.number("start_angle", 0.0, unit="rad")
    if kind == "circle":
        spec = PathSpec(
            kind, radius_m=sec.number("radius", unit="m", gt=0, required=True), **placed
        )
    elif kind == "ellipse":
        axes = sec.pair("semi_axes", None, "m")
        if min(axes) <= 0:
            sec.fail("semi_axes", f"must be > 0 m, got {list(axes)}")
        spec = PathSpec(kind, semi_axes_m=axes, **placed)
    elif kind == "figure_eight":
        half_w = sec.number("half_width", unit="m", gt=0, required=True)
        spec = PathSpec(
            kind,
            half_width_m=half_w,
            half_height_m=sec.number("half_height", half_w / 2, unit="m", gt=0),
            **placed,
        )
    elif kind == "line":
        spec = PathSpec(
            kind,
            start_m=sec.pair("start", (0.0, 0.0), "m"),
            heading_rad=sec.number("heading", 0.0, unit="rad"),
            length_m=sec.number("length", unit="m", gt=0, required=True),
        )
    else:
        spec = _waypoints(sec)
    sec.finish()
    return spec


# Read the waypoints of a `waypoints` path.
def _waypoints(sec: _Section) -> PathSpec:
    raw = sec.raw("points", required=True)
    if not isinstance(raw, list) or len(raw) < 3:
        sec.fail("points", f"must be a list of at least 3 [x, y] points in m, got {show(raw)}")
    if len(raw) > MAX_WAYPOINTS:
        sec.fail(
            "points",
            f"must be at most {MAX_WAYPOINTS} points (planning takes about 10 ms a point), "
            f"got {len(raw)} points",
        )
    points = []
    for i, p in enumerate(raw):
        ok = isinstance(p, list) and len(p) == 2
        if not ok or any(isinstance(v, bool) or not isinstance(v, int | float) for v in p):
            sec.fail(f"points[{i}]", f"must be [x, y] in m, got {show(p)}")
        if not all(math.isfinite(_as_float(v)) for v in p) or any(
            abs(v) > UNIT_LIMITS["m"] for v in p
        ):
            sec.fail(
                f"points[{i}]",
                f"must be finite numbers within ±{UNIT_LIMITS['m']:g} m, got {show(p)}",
            )
        points.append((float(p[0]), float(p[1])))
    for i in range(1, len(points)):
        if math.dist(points[i], points[i - 1]) < 1e-6:
            sec.fail(f"points[{i}]", f"repeats the previous point, got {list(points[i])}")
    closed = sec.flag("closed", False)
    if closed and math.dist(points[0], points[-1]) < 1e-6:
        sec.fail("points", "a closed path must not repeat its first point at the end")
    return PathSpec("waypoints", points_m=tuple(points), closed=closed)


# Read the `speed` section.
def _speed(sec: _Section, solved: bool) -> Speed:
    law = sec.choice("law", ("constant", "trapezoid"))
    speed = sec.number("speed", unit="m/s", gt=0, required=not solved)
    if solved and speed is not None:
        sec.fail("speed", f"must be left out when both duration and laps are given, got {speed:g}")
    accel = None
    if law == "trapezoid":
        accel = sec.number("accel", unit="m/s^2", gt=0, required=True)
    stop = sec.flag("stop_at_end", True) if law == "trapezoid" else True
    sec.finish()
    return Speed(law, speed, accel, stop)


# Read the paper model's `initial_state` section.
def _initial(sec: _Section) -> InitialState:
    q = sec.vector("q", length=4, unit="(m, rad, m, rad)", required=True, within=UNIT_LIMITS["m"])
    qd = sec.vector(
        "qd", length=4, unit="(m/s, rad/s, m/s, rad/s)", required=True, within=UNIT_LIMITS["m/s"]
    )
    if q[0] <= 0 or q[2] <= 0:
        sec.fail("q", f"radii r1 and r2 must be > 0 m, got {list(q)}")
    sec.finish()
    return InitialState(q, qd)


# Read the optional `controller` mapping: device parameters by name, each checked against the
# range the protocol gives it (uktool.wire.params), so that no value the device cannot hold
# gets past loading.
def _controller(sec: _Section) -> dict[str, float]:
    out: dict[str, float | None] = {}
    for key in list(sec.data):
        out[str(key)] = sec.number(str(key))
    controller_to_raw(out, sec.source)  # refuses a null, a non-number or an out-of-range value
    return {k: v for k, v in out.items() if v is not None}


# Parse and validate a mission already loaded from YAML (`sha256`: of the bytes it came from).
def parse_mission(data: Any, source: str, sha256: str = "") -> Mission:
    top = _Section(source, "", data)
    robot = _robot(top.section("robot", required=True))
    path = _path(top.section("path", required=True))
    duration = top.number("duration", unit="s", gt=0)
    laps = top.number("laps", gt=0)
    if duration is None and laps is None:
        top.fail("duration", "is required (or give laps)")
    if laps is not None and not path.is_closed and laps != 1:
        top.fail("laps", f"an open path is run once (laps: 1), got {laps:g}")
    speed = initial = None
    if robot.model == "paper":
        if path.kind != "circle":
            top.fail("path.kind", f"the paper model follows only a circle, got {path.kind!r}")
        if "speed" in top.data:
            top.fail("speed", "the paper model takes its motion from initial_state")
        initial = _initial(top.section("initial_state", required=True))
        if laps is not None and initial.qd[1] == 0:
            top.fail("initial_state.qd", "theta1 rate must be non-zero to count laps, got 0")
        if duration is not None and laps is not None:
            top.fail("laps", "give duration or laps for the paper model, not both")
    else:
        if "initial_state" in top.data:
            top.fail(
                "initial_state", "is only used by the paper model (diff_drive starts on the path)"
            )
        speed = _speed(
            top.section("speed", required=True), solved=duration is not None and laps is not None
        )
    control = _control(top.section("control"))
    mission = Mission(
        source=source,
        name=_name(top, Path(source).stem),
        robot=robot,
        path=path,
        speed=speed,
        initial_state=initial,
        duration_s=duration,
        laps=laps,
        sample_rate_hz=top.number(
            "sample_rate", default_sample_rate(control), unit="Hz", gt=0, le=100000
        ),
        solver=_solver(top.section("solver")),
        control=control,
        table=_table(top.section("table")),
        controller=_controller(top.section("controller")),
        sha256=sha256,
    )
    top.finish()
    if duration is not None:  # a run solved from laps is checked once its length is known
        check_run_length(mission, duration)
    return mission


# The sample rate when the mission gives none: DEFAULT_SAMPLE_RATE_HZ, or the control rate when
# that is higher (coarser samples would make the compiled rate target a staircase of ticks).
def default_sample_rate(control: Control) -> float:
    return max(DEFAULT_SAMPLE_RATE_HZ, control.rate_hz)


# Refuse a run longer than MAX_DURATION_S, or with more than MAX_SAMPLES profile samples or
# MAX_TICKS control ticks, naming the field that set its length (`duration`, or `laps` when the
# duration was solved from them).
def check_run_length(mission: Mission, duration: float) -> None:
    field = "duration" if mission.duration_s is not None else "laps"
    value = mission.duration_s if mission.duration_s is not None else mission.laps
    if duration > MAX_DURATION_S:
        mission_fail(
            mission,
            field,
            f"gives a {duration:.4g} s run, more than the {MAX_DURATION_S:g} s a mission may "
            f"last, got {value:g}",
        )
    for what, rate, most, key in (
        ("control ticks", mission.control.rate_hz, MAX_TICKS, "control.rate"),
        ("samples", mission.sample_rate_hz, MAX_SAMPLES, "sample_rate"),
    ):
        count = duration * rate
        if count > most:
            mission_fail(
                mission,
                field,
                f"gives a {duration:.4g} s run of {count:.4g} {what} at {key} {rate:g} Hz, "
                f"more than the {most} a mission may hold (lower {key}), got {value:g}",
            )


# Raise an InputError about a field of a loaded mission.
def mission_fail(mission: Mission, field: str, problem: str) -> None:
    raise InputError(mission.source, field, problem)


# The mission's name: text (or a number) of at most NAME_LIMIT characters.
def _name(sec: _Section, default: str) -> str:
    value = sec.raw("name", default)
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        sec.fail("name", f"must be text, got {show(value)}")
    text = str(value) if not isinstance(value, int) or value.bit_length() < 1000 else ""
    if not text or len(text) > NAME_LIMIT:
        sec.fail("name", f"must be 1 to {NAME_LIMIT} characters, got {show(value)}")
    return text


# Read the `solver` section.
def _solver(sec: _Section) -> Solver:
    d = Solver()
    out = Solver(
        method=sec.choice("method", SOLVER_METHODS, d.method),
        rtol=sec.number("rtol", d.rtol, gt=0, le=0.1),
        atol=sec.number("atol", d.atol, gt=0, le=0.1),
        pinv_rcond=sec.number("pinv_rcond", d.pinv_rcond, gt=0, le=0.1),
        baumgarte_omega_radps=sec.number(
            "baumgarte_omega", d.baumgarte_omega_radps, unit="rad/s", ge=0
        ),
        baumgarte_zeta=sec.number("baumgarte_zeta", d.baumgarte_zeta, ge=0),
        max_step_s=sec.number("max_step", d.max_step_s, unit="s", gt=0),
    )
    sec.finish()
    return out


# Read the `control` section.
def _control(sec: _Section) -> Control:
    lo, hi = CONTROL_RATE_RANGE_HZ
    rate = sec.number("rate", 100.0, unit="Hz", gt=0)
    if not lo <= rate <= hi:
        sec.fail(
            "rate",
            f"must be in [{lo:g}, {hi:g}] Hz (a control period of 100..1000000 µs), got {rate:g}",
        )
    if abs(round(1e6 / rate) * rate - 1e6) > 1.0:
        sec.fail("rate", f"must be a whole number of µs per tick (1e6 / rate), got {rate:g} Hz")
    out = Control(rate_hz=rate)
    sec.finish()
    return out


# Read the `table` section.
def _table(sec: _Section) -> Table:
    out = Table(tolerance_mps=sec.number("tolerance", 0.001, unit="m/s", gt=0))
    sec.finish()
    return out


# A mission with its top-level `include:` (one file or a list, relative to the mission) merged
# in: each robot file's robot and controller values, under the mission's own (which win).
def resolve_includes(data: Any, path: Path, source: str) -> Any:
    if not isinstance(data, dict) or "include" not in data:
        return data
    names = data["include"]
    single = isinstance(names, str)
    if single:
        names = [names]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise InputError(
            source,
            "include",
            f"must be a file name or a list of file names, got {show(data['include'])}",
        )
    included: dict[str, dict] = {}
    for i, name in enumerate(names):  # a later file's values win over an earlier one's
        field = "include" if single else f"include[{i}]"
        inc = path.parent / name
        if not inc.is_file():
            raise InputError(source, field, f"no such file {show(name)} (next to {source})")
        for key, section in read_robot_file(inc, inc.name).items():
            included[key] = {**included.get(key, {}), **section}
    merged = {k: v for k, v in data.items() if k != "include"}
    for key, section in included.items():
        own = merged.get(key)
        if own is None or isinstance(own, dict):  # anything else fails in parse_mission
            merged[key] = {**section, **(own or {})}
    return merged


# Load and validate a mission file (with its included robot files). The file is read once: the
# Mission's sha256 is of the very bytes that were parsed, whatever happens to the file later.
def load_mission(path: str | Path) -> Mission:
    path = Path(path)
    source = path.name
    raw = read_bytes(path, str(path))  # a file not found is named as given, directory and all
    data = resolve_includes(parse_yaml(raw, source), path, source)
    return parse_mission(data, source, hashlib.sha256(raw).hexdigest())
