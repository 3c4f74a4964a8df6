"""Run logs: the telemetry of one run as CSV, with a header that traces it to what produced it.

Format `uktool-run-log/3` (docs/field-trial.md, "The run log"): lines starting with `# ` hold
`key: <JSON value>` pairs (every RunHeader field: mission and its SHA-256, table CRC and size,
firmware build, every device parameter, robot geometry, control period, laps, uktool version, host);
then one CSV header row and one row per TELEMETRY frame with the raw integer fields as the device
sent them, plus the host's receive time and the lap (1-based) the row belongs to, then the same
in SI units (SI_COLUMNS: robot time, each wheel's travel in m and speed in m/s, the odometry pose
in the start frame), computed from the raw fields and the header's geometry by the pure functions
below, which the report uses too. Each lap is one RUN of the stored table, so `tick` and the
counts start again from zero in every lap (the odometry runs on across laps). A trailing
`# outcome:` line says how the run ended. Version 2 logs (no SI columns) and version 1 logs (no
`lap` column either, read as one lap) are read too, with their SI columns computed on reading.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from uktool.errors import InputError
from uktool.mission.model import fill_wheel_radii, wheel_radius_of

# Columns of a run log, in order: the TELEMETRY fields plus the host's receive time.
COLUMNS: tuple[str, ...] = (
    "host_time_s",
    "lap",
    "tick",
    "state",
    "flags",
    "left_ref_counts",
    "left_meas_counts",
    "left_ref_rate_q16",
    "left_meas_rate_q16",
    "left_pwm",
    "right_ref_counts",
    "right_meas_counts",
    "right_ref_rate_q16",
    "right_meas_rate_q16",
    "right_pwm",
)
# The SI columns after the raw ones: robot time since the run's start (laps end to end), each
# wheel's reference and measured travel within the lap (m) and speed (m/s), and the odometry pose
# of the axle midpoint in the start frame (origin where the run started, x along the initial
# heading; m, m, rad unwrapped), dead-reckoned from the measured counts across all laps.
SI_COLUMNS: tuple[str, ...] = (
    "time_s",
    "left_ref_travel_m",
    "left_meas_travel_m",
    "left_ref_speed_mps",
    "left_meas_speed_mps",
    "right_ref_travel_m",
    "right_meas_travel_m",
    "right_ref_speed_mps",
    "right_meas_speed_mps",
    "x_m",
    "y_m",
    "heading_rad",
)
FORMAT = "uktool-run-log/3"
# the columns of every format read: version 2 has no SI columns, version 1 no lap column either
FORMAT_COLUMNS: dict[str, tuple[str, ...]] = {
    "uktool-run-log/1": tuple(c for c in COLUMNS if c != "lap"),
    "uktool-run-log/2": COLUMNS,
    FORMAT: COLUMNS + SI_COLUMNS,
}
SI_TOLERANCE = 1e-6  # an SI cell may differ from its recomputed value by its printed resolution


@dataclass(frozen=True)
class RunHeader:
    """What produced a run: mission, table, firmware, parameters, and the units of the columns."""

    period_us: int
    counts_per_rev: int
    wheel_radius_m: float
    track_width_m: float
    table_crc32: int
    mission: str | None = None
    firmware: str | None = None
    port: str | None = None
    started_utc: str | None = None
    params: dict[str, int] = field(default_factory=dict)
    laps: int = 1  # how many times the table was run back to back
    table_bytes: int | None = None
    mission_sha256: str | None = None  # of the mission file's bytes that were compiled (read once)
    uktool_version: str | None = None
    host: str | None = None  # the computer that ran the robot
    outcome: str | None = None  # "completed", "stopped", "fault: ..." once the run has ended
    # each wheel's effective radius the table was compiled with (0: wheel_radius_m, their mean)
    wheel_radius_left_m: float = 0.0
    wheel_radius_right_m: float = 0.0

    def __post_init__(self) -> None:
        fill_wheel_radii(self)

    def radius_m(self, side: str) -> float:
        """The effective radius of the wheel named "left" or "right", m."""
        return wheel_radius_of(self, side)


# Whether a header has the robot's geometry (wheel radii and track; a run without a mission has
# none).
def has_geometry(h: RunHeader) -> bool:
    return h.radius_m("left") > 0 and h.radius_m("right") > 0 and h.track_width_m > 0


# Metres of wheel travel per encoder count of one wheel, with the radius the table was built for
# (0 when the log has no geometry).
def metres_per_count(h: RunHeader, side: str) -> float:
    return 2 * math.pi * h.radius_m(side) / h.counts_per_rev


# Metres per second per Q16.16 count-per-tick of one wheel's rate.
def mps_per_q16(h: RunHeader, side: str) -> float:
    return metres_per_count(h, side) / (h.period_us * 1e-6) / 65536.0


# Robot time of a row within its lap (s): telemetry of tick k is the state at the tick's end.
def tick_time_s(tick: int, period_us: int) -> float:
    return (tick + 1) * period_us * 1e-6


@dataclass(frozen=True)
class OdometryPose:
    """The axle midpoint's pose from the encoders: position (m) and heading (rad, unwrapped)."""

    x_m: float = 0.0
    y_m: float = 0.0
    heading_rad: float = 0.0


# Advance a pose by one step of wheel travel (m): the heading at the step's middle carries the
# step (second-order accurate; exact for a straight step).
def odometry_step(p: OdometryPose, left_m: float, right_m: float, track_m: float) -> OdometryPose:
    turn = (right_m - left_m) / track_m
    mid = p.heading_rad + 0.5 * turn
    ahead = 0.5 * (left_m + right_m)
    return OdometryPose(
        p.x_m + ahead * math.cos(mid), p.y_m + ahead * math.sin(mid), p.heading_rad + turn
    )


class SiConverter:
    """Raw rows, in order, into their SI_COLUMNS values (time and odometry run across laps)."""

    def __init__(self, header: RunHeader):
        self.header = header
        h = header
        self._m = {s: metres_per_count(h, s) for s in ("left", "right")}
        self._mps = {s: mps_per_q16(h, s) for s in ("left", "right")}
        self._known = has_geometry(h)
        self._lap: int | None = None
        self._counts = (0, 0)  # measured counts of the previous row of this lap
        self._offset_s = 0.0  # time_s at the end of the laps before this one
        self._time_s = 0.0
        self.pose = OdometryPose()

    # The SI values of the next raw row (a mapping with the COLUMNS keys; `lap` defaults to 1).
    def row(self, raw: dict) -> dict[str, float]:
        lap = raw.get("lap", 1)
        if lap != self._lap:  # a new RUN: counts from zero, time after the laps before
            self._lap, self._counts, self._offset_s = lap, (0, 0), self._time_s
        self._time_s = self._offset_s + tick_time_s(raw["tick"], self.header.period_us)
        out = {"time_s": self._time_s}
        if not self._known:  # logged without a mission: no geometry, no metres
            return out | {c: math.nan for c in SI_COLUMNS[1:]}
        for side in ("left", "right"):
            m, mps = self._m[side], self._mps[side]
            out[f"{side}_ref_travel_m"] = raw[f"{side}_ref_counts"] * m
            out[f"{side}_meas_travel_m"] = raw[f"{side}_meas_counts"] * m
            out[f"{side}_ref_speed_mps"] = raw[f"{side}_ref_rate_q16"] * mps
            out[f"{side}_meas_speed_mps"] = raw[f"{side}_meas_rate_q16"] * mps
        left, right = raw["left_meas_counts"], raw["right_meas_counts"]
        self.pose = odometry_step(
            self.pose,
            (left - self._counts[0]) * self._m["left"],
            (right - self._counts[1]) * self._m["right"],
            self.header.track_width_m,
        )
        self._counts = (left, right)
        return out | {
            "x_m": self.pose.x_m,
            "y_m": self.pose.y_m,
            "heading_rad": self.pose.heading_rad,
        }


# The SI columns of raw columns (every COLUMNS name), computed row by row.
def si_columns(header: RunHeader, columns: dict[str, list]) -> dict[str, list[float]]:
    conv = SiConverter(header)
    out: dict[str, list[float]] = {c: [] for c in SI_COLUMNS}
    for i in range(len(columns["tick"])):
        values = conv.row({c: columns[c][i] for c in COLUMNS})
        for c in SI_COLUMNS:
            out[c].append(values[c])
    return out


@dataclass(frozen=True)
class RunLog:
    """A parsed run log: its header, one integer column per COLUMNS name (host_time_s float) and
    one float column per SI_COLUMNS name (NaN where the header has no geometry)."""

    header: RunHeader
    columns: dict[str, list]

    def __len__(self) -> int:
        return len(self.columns["tick"])

    # The lap numbers present, in order (1 for a single run).
    def lap_numbers(self) -> list[int]:
        return sorted(set(self.columns["lap"]))

    # The log under a header with this geometry (a log made without a mission has none), its SI
    # columns computed again.
    def with_geometry(
        self, radius_m: float, track_m: float, left_m: float = 0.0, right_m: float = 0.0
    ) -> RunLog:
        h = replace(
            self.header,
            wheel_radius_m=radius_m,
            track_width_m=track_m,
            wheel_radius_left_m=left_m,
            wheel_radius_right_m=right_m,
        )
        raw = {c: self.columns[c] for c in COLUMNS}
        return RunLog(h, raw | si_columns(h, raw))

    # Whether the header has the robot's geometry (wheel radii and track).
    def has_geometry(self) -> bool:
        return has_geometry(self.header)

    # The rows of one lap as a log of its own (same header).
    def lap(self, number: int) -> RunLog:
        keep = [i for i, n in enumerate(self.columns["lap"]) if n == number]
        return RunLog(self.header, {c: [v[i] for i in keep] for c, v in self.columns.items()})


# Open a run log for writing: the header lines and the CSV column row; returns a row writer.
class RunLogWriter:
    """Writes a run log row by row (flushed per row, so a crash keeps what was measured)."""

    def __init__(self, path: str | Path, header: RunHeader):
        self.path = Path(path)
        self._file = open(self.path, "w", newline="")  # noqa: SIM115 - closed in close()
        self._file.write(f"# format: {json.dumps(FORMAT)}\n")
        for key, value in asdict(header).items():
            if key != "outcome":
                self._file.write(f"# {key}: {json.dumps(value, sort_keys=True)}\n")
        self._csv = csv.writer(self._file)
        self._csv.writerow(COLUMNS + SI_COLUMNS)
        self._si = SiConverter(header)

    # Append one telemetry row (a mapping with every COLUMNS key; `lap` defaults to 1) and its SI
    # values.
    def write(self, row: dict) -> None:
        si = self._si.row(row)
        raw = [_fmt(row[c] if c != "lap" else row.get("lap", 1)) for c in COLUMNS]
        self._csv.writerow(raw + [_fmt_si(si[c]) for c in SI_COLUMNS])
        self._file.flush()

    # Record how the run ended as a trailing header line, and close the file.
    def close(self, outcome: str | None = None) -> None:
        if outcome is not None:
            self._file.write(f"# outcome: {json.dumps(outcome)}\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc) -> None:
        if not self._file.closed:
            self.close()


# Format one cell: integers as integers, times with microsecond resolution.
def _fmt(value) -> str:
    return f"{value:.6f}" if isinstance(value, float) else str(int(value))


# Format one SI cell: 1 µm, 1 µm/s, 1 µrad, 1 µs; empty when unknown (no geometry).
def _fmt_si(value: float) -> str:
    return "" if math.isnan(value) else f"{value:.6f}"


# Read a run log, raising InputError naming the file, the line and the problem.
def read_runlog(path: str | Path) -> RunLog:
    path = Path(path)
    name = path.name
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(name, "", f"cannot read run log: {exc.strerror}") from None
    meta: dict = {}
    rows: list[str] = []
    lines = text.splitlines()
    if lines and not text.endswith("\n") and not lines[-1].startswith("#"):
        lines.pop()  # a row cut off mid-line (the run was killed): it was never written whole
    for lineno, line in enumerate(lines, 1):
        if line.startswith("# "):
            key, sep, value = line[2:].partition(": ")
            if not sep:
                raise InputError(name, f"line {lineno}", f"header line without ': ', got {line!r}")
            try:
                meta[key] = json.loads(value)
            except json.JSONDecodeError:
                raise InputError(
                    name, f"line {lineno}", f"header {key} is not JSON, got {value!r}"
                ) from None
        elif line.strip():
            rows.append(line)
    if meta.get("format") not in FORMAT_COLUMNS:
        raise InputError(
            name, "format", f"not a uktool run log (want {FORMAT}), got {meta.get('format')!r}"
        )
    cols = _columns_from(name, rows, FORMAT_COLUMNS[meta["format"]])
    cols.setdefault("lap", [1] * len(cols["tick"]))
    header = _header_from(name, meta)
    raw = {c: cols[c] for c in COLUMNS}
    si = si_columns(header, raw)
    if SI_COLUMNS[0] in cols:
        _check_si(name, cols, si)
    return RunLog(header, raw | si)


# Refuse a log whose SI cells are not what its raw cells and header give.
def _check_si(name: str, cols: dict[str, list], si: dict[str, list[float]]) -> None:
    for c in SI_COLUMNS:
        for i, (got, want) in enumerate(zip(cols[c], si[c], strict=True)):
            if math.isnan(got) != math.isnan(want) or abs(got - want) > SI_TOLERANCE:
                raise InputError(
                    name,
                    f"row {i + 2}.{c}",
                    f"{got:g} does not follow from the raw columns and the header ({want:.6f})",
                )


# Build the typed header from the parsed `# key: value` lines.
def _header_from(name: str, meta: dict) -> RunHeader:
    known = set(RunHeader.__dataclass_fields__)
    args = {k: v for k, v in meta.items() if k in known}
    missing = [
        k
        for k in ("period_us", "counts_per_rev", "wheel_radius_m", "track_width_m", "table_crc32")
        if k not in args
    ]
    if missing:
        raise InputError(name, missing[0], "missing from the run log header")
    for key, lo, integer in _HEADER_NUMBERS:
        value = args.get(key, lo)
        if (
            isinstance(value, bool)
            or not isinstance(value, int if integer else (int, float))
            or value < lo
        ):
            kind = "an integer" if integer else "a number"
            raise InputError(name, key, f"must be {kind} >= {lo}, got {value!r}")
    return RunHeader(**args)


# Header fields that must be numbers: (name, smallest value, integer?).
_HEADER_NUMBERS = (
    ("period_us", 1, True),
    ("counts_per_rev", 1, True),
    ("wheel_radius_m", 0, False),
    ("track_width_m", 0, False),
    ("wheel_radius_left_m", 0, False),
    ("wheel_radius_right_m", 0, False),
    ("table_crc32", 0, True),
    ("laps", 1, True),
)


# Parse the CSV part into columns, checking the column row and every cell.
def _columns_from(name: str, rows: list[str], columns: tuple[str, ...]) -> dict[str, list]:
    if not rows:
        raise InputError(name, "columns", "the run log has no column row")
    reader = csv.reader(rows)
    head = tuple(next(reader))
    if head != columns:
        raise InputError(name, "columns", f"expected {','.join(columns)}, got {','.join(head)}")
    cols: dict[str, list] = {c: [] for c in columns}
    for i, cells in enumerate(reader, 2):
        if len(cells) != len(columns):
            raise InputError(name, f"row {i}", f"{len(cells)} cells, expected {len(columns)}")
        for c, cell in zip(columns, cells, strict=True):
            try:
                cols[c].append(_cell(c, cell))
            except ValueError:
                raise InputError(name, f"row {i}.{c}", f"not a number, got {cell!r}") from None
    return cols


# One cell's value: an integer, host_time_s a float, an SI cell a float (empty: NaN).
def _cell(column: str, cell: str) -> int | float:
    if column in _SI_SET:
        return math.nan if cell == "" else float(cell)
    return float(cell) if column == "host_time_s" else int(cell)


_SI_SET = frozenset(SI_COLUMNS)
