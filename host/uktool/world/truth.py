"""The truth CSV: the chassis' true pose and each wheel's slip at every control tick of a run.

One row per control tick of each run in an emulator session, written by both emulators when they
run on a world (`uktool emulate ... --truth FILE`, `emu://?world=PATH&truth=PATH`):

    run,tick,t_s,x_m,y_m,heading_rad,slip_left_mps,slip_right_mps

`run` counts the RUNs of the session from 1; `tick` is the run tick the row belongs to (the
TELEMETRY `tick` of the same instant: the pose when that tick latched the encoder counts; tick 0
is the pose at RUN); `t_s` is seconds since RUN (tick x the control period). The pose is in the
frame of the run's start pose, which is the planned path's frame: x forward along the start
heading, y to its left, heading counter-clockwise from the start heading. A wheel's slip is its
contact point's speed along its rolling direction minus its rim speed (true radius x rate):
positive when the ground moves faster than the rim (skidding), negative when the wheel spins.
Pure data and file I/O; no physics here.
"""

from __future__ import annotations

import csv
import math
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import IO

from uktool.errors import InputError

COLUMNS = ("run", "tick", "t_s", "x_m", "y_m", "heading_rad", "slip_left_mps", "slip_right_mps")
# A measured truth file (uktool track: an overhead camera) has one row per video frame, not per
# tick: `tick` is the control tick nearest the frame's instant, `t_s` that instant since RUN, the
# slips are unknown (empty), and a last column gives the frame's quality (the marker's
# reprojection error, pixels). Frames without the robot are absent: gaps, never guesses.
MEASURED_COLUMNS = (*COLUMNS, "quality_px")


@dataclass(frozen=True)
class TruthRow:
    """The true state at one control tick of a run (the columns of the truth CSV)."""

    run: int
    tick: int
    t_s: float
    x_m: float
    y_m: float
    heading_rad: float
    slip_left_mps: float
    slip_right_mps: float
    quality_px: float | None = None  # measured files only (MEASURED_COLUMNS); slips then NaN

    @property
    def measured(self) -> bool:
        """True for a row of a measured (camera) file: one per frame, not per tick."""
        return self.quality_px is not None


@dataclass(frozen=True)
class Pose:
    """A planar pose: position and heading (counter-clockwise from +x)."""

    x_m: float
    y_m: float
    heading_rad: float

    # This pose expressed in the frame of `origin` (origin at its position, x along its heading).
    def relative_to(self, origin: Pose) -> Pose:
        dx, dy = self.x_m - origin.x_m, self.y_m - origin.y_m
        c, s = math.cos(origin.heading_rad), math.sin(origin.heading_rad)
        return Pose(c * dx + s * dy, -s * dx + c * dy, self.heading_rad - origin.heading_rad)


class TruthWriter:
    """Appends truth rows to an open text file, header first; flushes each run's last row."""

    def __init__(self, f: IO[str]) -> None:
        self._f = f
        self._w = csv.writer(f, lineterminator="\n")
        self._w.writerow(COLUMNS)

    # One row, numbers with enough digits for micrometres and microradians.
    def write(self, row: TruthRow) -> None:
        r = astuple(row)[: len(COLUMNS)]
        self._w.writerow([r[0], r[1], f"{r[2]:.3f}"] + [f"{v:.7f}" for v in r[3:]])

    # Push what was written to the file (the end of a run).
    def flush(self) -> None:
        self._f.flush()


class MeasuredTruthWriter:
    """Writes a measured truth file (MEASURED_COLUMNS): a row per frame that saw the robot, after
    `# key: value` notes saying how it was measured (read_truth_notes)."""

    def __init__(self, f: IO[str], notes: dict[str, str] | None = None) -> None:
        self._f = f
        for key, value in (notes or {}).items():
            f.write(f"# {key}: {value}\n")
        self._w = csv.writer(f, lineterminator="\n")
        self._w.writerow(MEASURED_COLUMNS)

    # One frame's row (slips empty: a camera does not see them).
    def write(self, row: TruthRow) -> None:
        r = astuple(row)
        pose = [f"{v:.7f}" for v in r[3:6]]
        self._w.writerow([r[0], r[1], f"{r[2]:.4f}", *pose, "", "", f"{row.quality_px:.3f}"])

    # Push what was written to the file (the end of a run).
    def flush(self) -> None:
        self._f.flush()


def read_truth(path: Path) -> list[TruthRow]:
    """Every row of a truth CSV; InputError naming the file, the row and the field otherwise."""
    src = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(src, "file", f"cannot read ({exc.strerror})") from None
    rows = list(csv.reader(line for line in text.splitlines() if not line.startswith("#")))
    if not rows or tuple(rows[0]) not in (COLUMNS, MEASURED_COLUMNS):
        got = ",".join(rows[0]) if rows else "an empty file"
        raise InputError(src, "header", f"must be {','.join(COLUMNS)}, got {got}")
    columns = tuple(rows[0])
    measured = columns == MEASURED_COLUMNS
    out: list[TruthRow] = []
    kinds = [f.type for f in fields(TruthRow)][: len(columns)]
    for i, raw in enumerate(rows[1:], start=2):
        if len(raw) != len(columns):
            raise InputError(src, f"line {i}", f"needs {len(columns)} fields, got {len(raw)}")
        values: list[int | float] = []
        for name, kind, text_value in zip(columns, kinds, raw, strict=True):
            if measured and name.startswith("slip") and text_value == "":
                values.append(math.nan)  # a camera does not see slip
                continue
            try:
                value: int | float = int(text_value) if kind == "int" else float(text_value)
            except ValueError:
                raise InputError(src, f"line {i}.{name}", f"not a number: {text_value!r}") from None
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(src, f"line {i}.{name}", f"not finite: {text_value!r}")
            values.append(value)
        out.append(TruthRow(*values))  # type: ignore[arg-type]
    return out


def read_truth_notes(path: Path) -> dict[str, str]:
    """The `# key: value` lines before a measured truth file's header (how it was measured)."""
    notes: dict[str, str] = {}
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return notes
    for line in lines:
        if not line.startswith("#"):
            break
        key, _, value = line[1:].partition(":")
        notes[key.strip()] = value.strip()
    return notes


def runs(rows: list[TruthRow]) -> dict[int, list[TruthRow]]:
    """The rows of each run, by run number, in tick order."""
    by_run: dict[int, list[TruthRow]] = {}
    for r in rows:
        by_run.setdefault(r.run, []).append(r)
    return {k: sorted(v, key=lambda r: r.tick) for k, v in by_run.items()}
