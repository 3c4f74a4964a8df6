"""`uktool calibrate odometry`: the robot's effective wheel radii and track from UMBmark squares.

The runs (all compiled with the robot's current geometry): `runs` squares of side L clockwise,
`runs` counter-clockwise, and one straight of known length for the scale. After each, the end
position (x forward from the start mark, y to the left, millimetres) is measured: typed by a
person, read from a file, or read from a truth CSV (an emulator's, or an overhead camera's).

The fit: UMBmark's published formulas (umbmark.umbmark: alpha, beta, Ed, Eb from the clusters'
centres of gravity) give the first estimate; the exact model of the runs (umbmark.simulate_*:
each wheel turns what the table commands, the true geometry moves the robot) is then solved for
the Ed, Eb and Es whose simulated ends match the two centres and the straight's end (least
squares over six coordinates, Gauss-Newton). The effective geometry is umbmark.corrected of the
current one. Everything here is pure; the runs themselves are odometry_runs.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uktool.calibrate import umbmark
from uktool.calibrate.umbmark import Geometry
from uktool.errors import InputError

SIDE_RANGE_M = (0.5, 4.0)
RUNS_RANGE = (1, 20)
STRAIGHT_RANGE_M = (0.2, 10.0)
KINDS = ("cw", "ccw", "straight")
FIT_ITERATIONS = 20
FIT_STEP = 1e-12  # Gauss-Newton stops when no parameter moves more than this
DIFF_STEP = 1e-7
NOMINAL = Geometry(0.0325, 0.0325, 0.2)  # the examples' robot
MIN_TYPED_MM = 1.0  # every typed end within this of the start: probably metres typed as mm


@dataclass(frozen=True)
class Plan:
    """The UMBmark runs: side of the squares, runs per direction, the straight's length, and
    the geometry the robot believes it has (its tables are compiled with it)."""

    side_m: float = 1.0
    runs: int = 5
    straight_m: float = 1.0
    geometry: Geometry = NOMINAL

    def names(self) -> list[str]:
        """Every run's name in the order they are driven: cw-1.., ccw-1.., straight."""
        out = [f"{d}-{i}" for d in ("cw", "ccw") for i in range(1, self.runs + 1)]
        return [*out, "straight"]


@dataclass(frozen=True)
class End:
    """A run's measured end position from the start mark, m (heading if measured, rad)."""

    x_m: float
    y_m: float
    heading_rad: float | None = None


@dataclass(frozen=True)
class Fit:
    """The calibration: UMBmark's figures, the exact fit and the effective geometry."""

    mark: umbmark.Umbmark
    ed: float
    eb: float
    es: float
    before: Geometry
    after: Geometry
    residual_m: float  # rms over the six fitted coordinates of model minus measurement
    straight_end: End

    @property
    def warnings(self) -> tuple[str, ...]:
        """UMBmark's warnings (unequal run counts, a cluster at noise level)."""
        return self.mark.warnings


# Check a plan's numbers (InputError naming the option).
def check_plan(plan: Plan, source: str = "options") -> Plan:
    checks = (
        ("side", plan.side_m, SIDE_RANGE_M, "m"),
        ("runs", plan.runs, RUNS_RANGE, ""),
        ("straight", plan.straight_m, STRAIGHT_RANGE_M, "m"),
    )
    for name, value, (low, high), unit in checks:
        if not (math.isfinite(value) and low <= value <= high):
            raise InputError(
                source, name, f"must be {low:g}..{high:g} {unit}, got {value:g}".strip()
            )
    return plan


# The kind of a run from its name ("cw-3" -> "cw").
def kind_of(name: str) -> str:
    return name.split("-")[0]


# Solve the exact model for (Ed, Eb, Es) from the cluster centres and the straight's end.
def fit(plan: Plan, ends: dict[str, End], source: str = "measurements") -> Fit:
    check_plan(plan, source)
    missing = [n for n in plan.names() if n not in ends]
    if missing:
        raise InputError(source, missing[0], f"no measurement for run {missing[0]}")
    cw = [(ends[n].x_m, ends[n].y_m) for n in plan.names() if kind_of(n) == "cw"]
    ccw = [(ends[n].x_m, ends[n].y_m) for n in plan.names() if kind_of(n) == "ccw"]
    mark = umbmark.umbmark(cw, ccw, plan.side_m, plan.geometry, source)
    straight = _straight_end(plan, ends["straight"], source)
    measured = np.array(
        [mark.cw.x_m, mark.cw.y_m, mark.ccw.x_m, mark.ccw.y_m, straight.x_m, straight.y_m]
    )
    p = np.array([mark.ed, mark.eb, math.hypot(straight.x_m, straight.y_m) / plan.straight_m])
    for _ in range(FIT_ITERATIONS):
        residual = _model(plan, p) - measured
        step = np.linalg.lstsq(_jacobian(plan, p), -residual, rcond=None)[0]
        p = p + step
        for name, value in zip(("ed", "eb", "es"), p, strict=True):
            umbmark.plausible(float(value), source, name)
        if float(np.max(np.abs(step))) < FIT_STEP:
            break
    rms = float(np.sqrt(np.mean((_model(plan, p) - measured) ** 2)))
    ed, eb, es = (float(v) for v in p)
    after = umbmark.corrected(plan.geometry, ed, eb, es)
    return Fit(mark, ed, eb, es, plan.geometry, after, rms, straight)


# The straight's end, checked: forward, roughly the commanded length.
def _straight_end(plan: Plan, end: End, source: str) -> End:
    distance = math.hypot(end.x_m, end.y_m)
    if not (math.isfinite(distance) and end.x_m > 0):
        raise InputError(source, "straight.x", f"must be > 0 (forward), got {end.x_m * 1000:g} mm")
    if not 0.8 <= distance / plan.straight_m <= 1.25:
        raise InputError(
            source,
            "straight",
            f"ended {distance * 1000:.0f} mm from the start after a {plan.straight_m * 1000:.0f} "
            "mm straight (allowed 0.8..1.25 times: is it in the right unit?)",
        )
    return end


# The simulated ends (cw x, y, ccw x, y, straight x, y) for p = (Ed, Eb, Es).
def _model(plan: Plan, p: np.ndarray) -> np.ndarray:
    true = umbmark.corrected(plan.geometry, float(p[0]), float(p[1]), float(p[2]))
    cw = umbmark.simulate_square(plan.side_m, "cw", plan.geometry, true)
    ccw = umbmark.simulate_square(plan.side_m, "ccw", plan.geometry, true)
    line = umbmark.simulate_straight(plan.straight_m, plan.geometry, true)
    return np.array([cw.x_m, cw.y_m, ccw.x_m, ccw.y_m, line.x_m, line.y_m])


# The model's Jacobian in (Ed, Eb, Es) by central differences.
def _jacobian(plan: Plan, p: np.ndarray) -> np.ndarray:
    columns = []
    for j in range(3):
        step = np.zeros(3)
        step[j] = DIFF_STEP
        columns.append((_model(plan, p + step) - _model(plan, p - step)) / (2 * DIFF_STEP))
    return np.column_stack(columns)


# The systematic error UMBmark predicts for the squares driven with `believed` on a robot whose
# true geometry is `true`: max distance of the cw and ccw ends from the start, m.
def predicted_error_m(plan: Plan, believed: Geometry, true: Geometry) -> float:
    ends = (umbmark.simulate_square(plan.side_m, d, believed, true) for d in ("cw", "ccw"))
    return max(math.hypot(e.x_m, e.y_m) for e in ends)


# Lines for the person: UMBmark's figures, the fit, the geometry before and after.
def summary_lines(plan: Plan, f: Fit) -> list[str]:
    m, b, a = f.mark, f.before, f.after
    after_error = predicted_error_m(plan, a, a) + f.residual_m
    return [
        f"cw end centre ({m.cw.x_m * 1e3:+.1f}, {m.cw.y_m * 1e3:+.1f}) mm, spread "
        f"{m.cw.spread_m * 1e3:.1f} mm; ccw end centre ({m.ccw.x_m * 1e3:+.1f}, "
        f"{m.ccw.y_m * 1e3:+.1f}) mm, spread {m.ccw.spread_m * 1e3:.1f} mm",
        f"UMBmark: alpha {math.degrees(m.alpha_rad):+.3f} deg, beta "
        f"{math.degrees(m.beta_rad):+.3f} deg, Ed {m.ed:.5f}, Eb {m.eb:.5f}",
        f"exact fit: Ed {f.ed:.5f}, Eb {f.eb:.5f}, Es {f.es:.5f} "
        f"(residual {f.residual_m * 1e3:.2f} mm)",
        f"wheel radius left {b.wheel_radius_left_m * 1e3:.3f} -> "
        f"{a.wheel_radius_left_m * 1e3:.3f} mm, right {b.wheel_radius_right_m * 1e3:.3f} -> "
        f"{a.wheel_radius_right_m * 1e3:.3f} mm; "
        f"track {b.track_width_m * 1e3:.2f} -> {a.track_width_m * 1e3:.2f} mm",
        f"systematic error of a {plan.side_m:g} m square (UMBmark E_max,syst): before "
        f"{m.e_max_syst_m * 1e3:.1f} mm, after (predicted) {after_error * 1e3:.1f} mm",
    ]


# The fit as a JSON-able dict.
def fit_json(plan: Plan, f: Fit) -> dict[str, Any]:
    m = f.mark
    return {
        "side_m": plan.side_m,
        "runs": plan.runs,
        "straight_m": plan.straight_m,
        "cw_centre_m": [m.cw.x_m, m.cw.y_m],
        "ccw_centre_m": [m.ccw.x_m, m.ccw.y_m],
        "spread_m": {"cw": m.cw.spread_m, "ccw": m.ccw.spread_m},
        "alpha_rad": m.alpha_rad,
        "beta_rad": m.beta_rad,
        "umbmark": {"ed": m.ed, "eb": m.eb},
        "ed": f.ed,
        "eb": f.eb,
        "es": f.es,
        "residual_m": f.residual_m,
        "e_max_syst_before_m": m.e_max_syst_m,
        "e_max_syst_after_m": predicted_error_m(plan, f.after, f.after) + f.residual_m,
        "before": _geometry_json(f.before),
        "after": _geometry_json(f.after),
        "warnings": list(f.warnings),
    }


# A geometry as the robot file spells it.
def _geometry_json(g: Geometry) -> dict[str, Any]:
    return {
        "wheel_radius": {
            "left": round(g.wheel_radius_left_m, 7),
            "right": round(g.wheel_radius_right_m, 7),
        },
        "track_width": round(g.track_width_m, 7),
    }


# The robot file document with the effective geometry (other sections and keys kept).
def robot_document(existing: dict | None, plan: Plan, f: Fit) -> dict[str, Any]:
    doc = dict(existing or {})
    robot = dict(doc.get("robot") or {})
    robot.update(_geometry_json(f.after))
    doc["robot"] = robot
    calibration = dict(doc.get("calibration") or {})
    calibration["odometry"] = {
        "method": "UMBmark (Borenstein & Feng 1996), exact fit of squares both ways and a straight",
        **{k: v for k, v in fit_json(plan, f).items() if k not in ("after",)},
    }
    doc["calibration"] = calibration
    return doc


# One typed answer: "x y" or "x y heading" in mm (and degrees); an End in m or an InputError.
def parse_typed(text: str, name: str, plan: Plan) -> End:
    parts = text.replace(",", " ").split()
    if len(parts) not in (2, 3):
        raise InputError(
            "input",
            name,
            f"type x and y in mm (and optionally the heading in degrees), got {text!r}",
        )
    values = []
    for label, part in zip(("x", "y", "heading"), parts, strict=False):
        try:
            value = float(part)
        except ValueError:
            raise InputError("input", f"{name}.{label}", f"not a number: {part!r}") from None
        if not math.isfinite(value):
            raise InputError("input", f"{name}.{label}", f"not a finite number: {part!r}")
        values.append(value)
    end = End(
        values[0] / 1000, values[1] / 1000, math.radians(values[2]) if len(values) == 3 else None
    )
    _check_magnitude(end, name, plan, "input", "mm")
    return end


# A typed or filed end farther from the start than the run could end: a unit slip or a failed run.
def _check_magnitude(end: End, name: str, plan: Plan, source: str, unit: str) -> None:
    limit = plan.straight_m * 1.25 if name == "straight" else plan.side_m * umbmark.END_SHARE
    for label, value in (("x", end.x_m), ("y", end.y_m)):
        if abs(value) > limit:
            shown = value * (1000 if unit == "mm" else 1)
            raise InputError(
                source,
                f"{name}.{label}",
                f"{shown:g} {unit} is farther than a {kind_of(name)} run of this size can end "
                f"({limit * (1000 if unit == 'mm' else 1):g} {unit}): is it in {unit}?",
            )


# Check all the typed or filed squares' ends together: all within MIN_TYPED_MM of the start
# (and not all zero) looks like metres given as millimetres.
def check_units(ends: dict[str, End], source: str) -> None:
    squares = [e for n, e in ends.items() if kind_of(n) != "straight"]
    largest_mm = max((max(abs(e.x_m), abs(e.y_m)) * 1000 for e in squares), default=0.0)
    if 0 < largest_mm < MIN_TYPED_MM:
        raise InputError(
            source,
            "unit",
            f"every square ended within {largest_mm:.3g} mm of the start: were the positions "
            "typed in metres? give millimetres",
        )


# A measurements file: YAML `unit: mm|m`, `cw: [[x, y], ...]`, `ccw: [...]`, `straight: [x, y]`.
def read_measurements(path: Path, plan: Plan) -> dict[str, End]:
    from uktool.mission.source import read_yaml

    source = str(path)
    data = read_yaml(path, source)
    if not isinstance(data, dict):
        raise InputError(source, "", "must be a mapping with unit, cw, ccw and straight")
    unit = data.get("unit")
    if unit not in ("mm", "m"):
        raise InputError(source, "unit", f"must be mm or m, got {unit!r}")
    scale = 0.001 if unit == "mm" else 1.0
    unknown = [k for k in data if k not in ("unit", *KINDS)]
    if unknown:
        raise InputError(source, str(unknown[0]), "unknown field (known: unit, cw, ccw, straight)")
    ends: dict[str, End] = {}
    for kind in ("cw", "ccw"):
        runs = data.get(kind)
        if not isinstance(runs, list) or len(runs) != plan.runs:
            got = len(runs) if isinstance(runs, list) else repr(runs)
            raise InputError(source, kind, f"must list {plan.runs} runs' [x, y], got {got}")
        for i, point in enumerate(runs, 1):
            ends[f"{kind}-{i}"] = _point(point, f"{kind}[{i - 1}]", source, scale)
    ends["straight"] = _point(data.get("straight"), "straight", source, scale)
    for name, end in ends.items():
        _check_magnitude(end, name, plan, source, unit)
    if unit == "mm":
        check_units(ends, source)
    return ends


# One [x, y] (or [x, y, heading_deg]) of a measurements file, in m.
def _point(value: Any, field: str, source: str, scale: float) -> End:
    if not isinstance(value, list) or len(value) not in (2, 3):
        raise InputError(source, field, f"must be [x, y] or [x, y, heading_deg], got {value!r}")
    for label, v in zip(("x", "y", "heading"), value, strict=False):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise InputError(source, f"{field}.{label}", f"not a number: {v!r}")
    heading = math.radians(value[2]) if len(value) == 3 else None
    return End(value[0] * scale, value[1] * scale, heading)


# A run's end from a truth CSV: the last row of run `run` (default: the last run), in m.
def end_from_truth(path: Path, run: int | None = None) -> End:
    from uktool.world.truth import read_truth, runs

    by_run = runs(read_truth(path))
    if not by_run:
        raise InputError(str(path), "run", "the truth file holds no run")
    number = max(by_run) if run is None else run
    if number not in by_run:
        raise InputError(str(path), "run", f"no run {number} (runs: {sorted(by_run)})")
    last = by_run[number][-1]
    return End(last.x_m, last.y_m, last.heading_rad)
