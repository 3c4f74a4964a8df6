"""Run logs: the telemetry of one run as CSV, with a header that traces it to what produced it.

Format `uktool-run-log/2` (docs/field-trial.md, "The run log"): lines starting with `# ` hold
`key: <JSON value>` pairs (every RunHeader field: mission and its SHA-256, table CRC and size,
firmware build, every device parameter, robot geometry, control period, laps, uktool version, host);
then one CSV header row and one row per TELEMETRY frame with the raw integer fields as the device
sent them, plus the host's receive time and the lap (1-based) the row belongs to. Each lap is one
RUN of the stored table, so `tick` and the counts start again from zero in every lap. A trailing
`# outcome:` line says how the run ended. Version 1 logs (no `lap` column) are read as one lap.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import asdict, dataclass, field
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
FORMAT = "uktool-run-log/2"
FORMATS_READ = ("uktool-run-log/1", FORMAT)  # version 1: the same without the lap column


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


@dataclass(frozen=True)
class RunLog:
    """A parsed run log: its header and one integer column per COLUMNS name (host_time_s float)."""

    header: RunHeader
    columns: dict[str, list]

    def __len__(self) -> int:
        return len(self.columns["tick"])

    # The lap numbers present, in order (1 for a single run).
    def lap_numbers(self) -> list[int]:
        return sorted(set(self.columns["lap"]))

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
        self._csv.writerow(COLUMNS)

    # Append one telemetry row (a mapping with every COLUMNS key; `lap` defaults to 1).
    def write(self, row: dict) -> None:
        self._csv.writerow([_fmt(row[c] if c != "lap" else row.get("lap", 1)) for c in COLUMNS])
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
    for lineno, line in enumerate(text.splitlines(), 1):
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
    if meta.get("format") not in FORMATS_READ:
        raise InputError(
            name, "format", f"not a uktool run log (want {FORMAT}), got {meta.get('format')!r}"
        )
    columns = COLUMNS if meta["format"] == FORMAT else tuple(c for c in COLUMNS if c != "lap")
    cols = _columns_from(name, rows, columns)
    cols.setdefault("lap", [1] * len(cols["tick"]))
    return RunLog(_header_from(name, meta), {c: cols[c] for c in COLUMNS})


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
                cols[c].append(float(cell) if c == "host_time_s" else int(cell))
            except ValueError:
                raise InputError(name, f"row {i}.{c}", f"not a number, got {cell!r}") from None
    return cols
