"""The field-trial report: one self-contained HTML page (figures as base64 PNG) beside its PNGs.

`build_field_report` splits a run log into laps and compares each with the plan
(uktool.report.analysis) and, given a truth file's rows, one lap with the chassis' true pose
(uktool.report.truth); `field_json` gives the numbers; `render_html` is a pure function from the
numbers and the PNG bytes to the page; `write_field_report` is the only I/O.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path

from uktool.device.runlog import RunLog
from uktool.errors import InputError
from uktool.planning.motion import Profile
from uktool.report.analysis import Report, build_report
from uktool.report.truth import TruthInput, TruthReport, build_truth_report

# The seed paper's robot on the same circle: planned lap and the lap it measured (s).
SEED_LAP_PLANNED_S = 25.13
SEED_LAP_MEASURED_S = 27.83

FIGURES = (
    ("run-path.png", "Odometry path over the planned path"),  # with truth: TRUE_PATH_CAPTION
    ("run-wheel-rates.png", "Planned, reference and measured wheel speeds"),
    ("run-tracking-errors.png", "Tracking errors over time"),
    ("run-pwm.png", "PWM duty per wheel"),
)
TRUE_PATH_CAPTION = "Planned, odometry and true paths"


@dataclass(frozen=True)
class Health:
    """What the telemetry says about the run besides tracking: saturation, losses, the end."""

    rows: int
    ticks_missing: int  # telemetry frames that never arrived (gaps in `tick` within a lap)
    saturated_pct: dict[str, float]  # share of rows with the wheel's PWM at its limit
    tx_dropped_rows: int  # rows flagged TX_DROPPED (the device's send buffer overflowed)
    outcome: str | None


@dataclass(frozen=True)
class FieldReport:
    """A run log compared with its plan, lap by lap, with what produced it."""

    log: RunLog
    profile: Profile
    laps: list[Report]
    health: Health
    mission_path: str
    mission_name: str
    truth: TruthReport | None = None  # one lap against the chassis' true pose, when given
    warnings: tuple[str, ...] = ()  # e.g. the mission does not match the log (report --force)


# Compare every lap of a run log with the plan (each lap is one replay of the table), and one lap
# (default: the last) with one run of a truth file when `truth` is given.
def build_field_report(
    log: RunLog,
    profile: Profile,
    mission_path: str,
    mission_name: str,
    truth: TruthInput | None = None,
    warnings: tuple[str, ...] = (),
) -> FieldReport:
    numbers = log.lap_numbers()
    laps = [build_report(log.lap(n), profile) for n in numbers]
    true = None
    if truth is not None:
        lap = numbers[-1] if truth.lap is None else truth.lap
        if lap not in numbers:
            held = ", ".join(str(n) for n in numbers)
            raise InputError("run log", "lap", f"no lap {lap} (it holds laps {held})")
        report = laps[numbers.index(lap)]
        true = build_truth_report(log.lap(lap), report, truth, lap, profile.lap_time_s)
    health = telemetry_health(log)
    return FieldReport(log, profile, laps, health, mission_path, mission_name, true, warnings)


# Saturation, lost frames and dropped sends, counted from the telemetry columns.
def telemetry_health(log: RunLog) -> Health:
    from uktool.wire.generated import TelemetryFlag as F

    cols, n = log.columns, len(log)
    divider = max(log.header.params.get("telemetry_divider", 1), 1)  # ticks between frames
    missing = 0
    for i in range(1, n):
        if cols["lap"][i] == cols["lap"][i - 1]:
            missing += max((cols["tick"][i] - cols["tick"][i - 1]) // divider - 1, 0)
    sat = {
        side: 100.0 * sum(1 for f in cols["flags"] if f & bit) / max(n, 1)
        for side, bit in (("left", F.SAT_LEFT), ("right", F.SAT_RIGHT))
    }
    dropped = sum(1 for f in cols["flags"] if f & F.TX_DROPPED)
    return Health(n, missing, sat, dropped, log.header.outcome)


# The numbers as JSON: lap 1's under the keys `uktool report --json` always had (odometry, as
# "measured_by" says), every lap under "laps", the truth comparison under "truth" (null without a
# truth file), plus telemetry health and the run's provenance.
def field_json(fr: FieldReport) -> dict:
    out = fr.laps[0].to_json()
    out["laps"] = [
        {"lap": n, **r.to_json()} for n, r in zip(fr.log.lap_numbers(), fr.laps, strict=True)
    ]
    h = fr.health
    out["telemetry"] = {
        "rows": h.rows,
        "ticks_missing": h.ticks_missing,
        "saturated_pct": h.saturated_pct,
        "tx_dropped_rows": h.tx_dropped_rows,
    }
    out["truth"] = fr.truth.to_json() if fr.truth is not None else None
    out["provenance"] = provenance(fr.log)
    out["warnings"] = list(fr.warnings)
    return out


# What produced the run, from the run-log header.
def provenance(log: RunLog) -> dict:
    h = log.header
    return {
        "mission": h.mission,
        "mission_sha256": h.mission_sha256,
        "table_crc32": f"0x{h.table_crc32:08x}",
        "table_bytes": h.table_bytes,
        "firmware": h.firmware,
        "port": h.port,
        "started_utc": h.started_utc,
        "host": h.host,
        "uktool_version": h.uktool_version,
        "laps": h.laps,
        "control_period_us": h.period_us,
        "counts_per_rev": h.counts_per_rev,
        "wheel_radius_m": h.wheel_radius_m,
        "wheel_radius_left_m": h.wheel_radius_left_m,
        "wheel_radius_right_m": h.wheel_radius_right_m,
        "track_width_m": h.track_width_m,
    }


# Write the PNG figures and report.html into out_dir; returns [report.html, *PNGs].
def write_field_report(fr: FieldReport, out_dir: Path) -> list[Path]:
    from uktool.report.run_figures import write_report_plots

    pngs = write_report_plots(fr.laps[0], fr.log, out_dir, fr.profile, fr.laps, fr.truth)
    figures = {p.name: p.read_bytes() for p in pngs}
    page = out_dir / "report.html"
    page.write_text(
        render_html(field_json(fr), fr.log.header.params, fr.mission_name, figures),
        encoding="utf-8",
    )
    return [page, *pngs]


# Report a run log against its plan into `out_dir`: the first lap's report and the files written
# (the log first).
def report_run(
    log_path: Path, profile: Profile, mission_path: str, mission_name: str, out_dir: Path
) -> tuple[Report, list[Path]]:
    from uktool.device.runlog import read_runlog

    field = build_field_report(read_runlog(log_path), profile, mission_path, mission_name)
    return field.laps[0], [log_path, *write_field_report(field, out_dir)]


# The whole page from the numbers, the device parameters and the PNG bytes (no I/O).
def render_html(
    numbers: dict, params: dict[str, int], mission_name: str, figures: dict[str, bytes]
) -> str:
    title = f"Field trial: {mission_name}"
    body = [
        f"<h1>{_e(title)}</h1>",
        _warnings_section(numbers.get("warnings", [])),
        _summary_section(numbers),
        _measured_by_section(numbers),
        _lap_section(numbers),
        _numbers_section(numbers),
        _truth_section(numbers),
        _health_section(numbers),
        _figures_section(figures, numbers.get("truth") is not None),
        _provenance_section(numbers["provenance"], params),
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>"
        + "\n".join(body)
        + "</body></html>\n"
    )


_CSS = (
    "body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #bbb;"
    "padding:.25em .6em;text-align:right}th{background:#eee}td.k,th.k{text-align:left}"
    "figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}.bad{color:#b00}"
    ".ok{color:#070}code{background:#f4f4f4;padding:0 .2em}"
    ".warn{border:2px solid #b00;background:#fee;padding:.5em 1em;margin:1em 0}"
)


# Escape text for HTML.
def _e(value: object) -> str:
    return html.escape("" if value is None else str(value))


# A number with a format, or "n/a" for None.
def _f(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


# What the reader must know before trusting the page (nothing when all is well).
def _warnings_section(warnings: list[str]) -> str:
    items = "".join(f"<li>{_e(w)}</li>" for w in warnings)
    return f'<div class="warn" id="warnings"><b>Warning</b><ul>{items}</ul></div>' if items else ""


# Outcome and the headline figures.
def _summary_section(n: dict) -> str:
    outcome = n["outcome"] or "unknown"
    cls = "ok" if outcome == "completed" else "bad"
    laps = len(n["laps"])
    return (
        f'<p>Outcome: <b class="{cls}" id="outcome">{_e(outcome)}</b>; {laps} '
        f"lap{'s' * (laps > 1)} of {_e(n['provenance']['mission'])}, table "
        f"<code>{_e(n['provenance']['table_crc32'])}</code>.</p>"
    )


# What the motion figures are measured with: odometry alone, or odometry and which are truth.
def _measured_by_section(n: dict) -> str:
    odometry = (
        "measured against the robot's own encoders (dead reckoning), not against the floor, so "
        "wheel slip does not show in them"
    )
    t = n.get("truth")
    if t is None:
        return (
            '<p id="measured-by">Every motion figure on this page (lap times, wheel travel, '
            f"path errors and the measured paths in the figures) is <b>odometry</b>: {odometry}."
            " No truth file was given.</p>"
        )
    return (
        '<p id="measured-by">The lap times, wheel travel and path errors under Lap time and '
        f"Numbers, and the odometry paths in the figures, are <b>odometry</b>: {odometry}. The "
        'figures under <a href="#truth-section">Truth</a> and the true path in the path figure '
        "are <b>truth</b>: the chassis' true pose from <code>"
        f"{_e(t['file'])}</code> (run {_e(t['run'])}, against lap {_e(t['lap'])}).</p>"
    )


# Lap time measured against planned, with the seed robot's figures as the reference point.
def _lap_section(n: dict) -> str:
    seed_pct = 100 * (SEED_LAP_MEASURED_S - SEED_LAP_PLANNED_S) / SEED_LAP_PLANNED_S
    rows = "".join(
        f'<tr><td class="k">lap {lap["lap"]}</td><td>{_f(lap["lap_time_s"], ".2f")} s</td>'
        f"<td>{_f(lap['lap_time_planned_s'], '.2f')} s</td>"
        f"<td>{_f(lap['lap_time_error_pct'], '+.2f')} %</td></tr>"
        for lap in n["laps"]
    )
    return (
        '<h2>Lap time</h2><table id="lap-times"><tr><th class="k"></th><th>measured</th>'
        f'<th>planned</th><th>error</th></tr>{rows}<tr><td class="k">seed paper\'s robot '
        f"(reference)</td><td>{SEED_LAP_MEASURED_S:.2f} s</td><td>{SEED_LAP_PLANNED_S:.2f} s"
        f"</td><td>{seed_pct:+.2f} %</td></tr></table><p>The seed paper's robot ran its "
        f"circle open loop and took {SEED_LAP_MEASURED_S} s for a lap planned at "
        f"{SEED_LAP_PLANNED_S} s; a lap here is timed from odometry (when the heading has "
        "turned as far as the planned lap).</p>"
    )


# Every number of every lap in one table.
def _numbers_section(n: dict) -> str:
    def row(label: str, fn) -> str:
        return (
            f'<tr><td class="k">{label}</td>'
            + "".join(f"<td>{fn(lap)}</td>" for lap in n["laps"])
            + "</tr>"
        )

    head = "".join(f"<th>lap {lap['lap']}</th>" for lap in n["laps"])
    rows = [row("duration [s]", lambda r: _f(r["duration_s"], ".2f"))]
    for side in ("left", "right"):
        rows += [
            row(
                f"{side} travel measured [m]",
                lambda r, s=side: _f(r["travel_m"][s]["measured"], ".4f"),
            ),
            row(
                f"{side} travel planned [m]",
                lambda r, s=side: _f(r["travel_m"][s]["planned"], ".4f"),
            ),
            row(f"{side} travel error [%]", lambda r, s=side: _f(r["travel_error_pct"][s], "+.3f")),
            row(
                f"{side} speed error rms [mm/s]",
                lambda r, s=side: _f(1000 * r["rate_error_rms_mps"][s], ".2f"),
            ),
            row(
                f"{side} speed error max [mm/s]",
                lambda r, s=side: _f(1000 * r["rate_error_max_mps"][s], ".2f"),
            ),
        ]
    rows += [
        row("path error max [mm]", lambda r: _f(1000 * r["path_error_max_m"], ".2f")),
        row("path error rms [mm]", lambda r: _f(1000 * r["path_error_rms_m"], ".2f")),
    ]
    return (
        f'<h2>Numbers</h2><table id="numbers"><tr><th class="k"></th>{head}</tr>'
        + "".join(rows)
        + "</table>"
    )


# One lap against the chassis' true pose, beside the same lap's odometry (nothing without truth).
def _truth_section(n: dict) -> str:
    t = n.get("truth")
    if t is None:
        return ""
    odo = next((lap for lap in n["laps"] if lap["lap"] == t["lap"]), None)

    # One table row: the truth figure and the odometry's (blank when it has none).
    def row(label: str, true: str, odometry: str = "") -> str:
        return f'<tr><td class="k">{label}</td><td>{true}</td><td>{odometry}</td></tr>'

    # The same lap's odometry figure, scaled and formatted.
    def odo_f(key: str, scale: float, fmt: str) -> str:
        v = None if odo is None or odo[key] is None else scale * odo[key]
        return _f(v, fmt)

    rows = [
        row("lap time [s]", _f(t["lap_time_s"], ".2f"), odo_f("lap_time_s", 1, ".2f")),
        row("planned lap time [s]", _f(t["lap_time_planned_s"], ".2f"), ""),
        row(
            "lap time error [%]",
            _f(t["lap_time_error_pct"], "+.2f"),
            odo_f("lap_time_error_pct", 1, "+.2f"),
        ),
        row(
            "path error max [mm]",
            _f(1000 * t["path_error_max_m"], ".2f"),
            odo_f("path_error_max_m", 1000, ".2f"),
        ),
        row(
            "path error rms [mm]",
            _f(1000 * t["path_error_rms_m"], ".2f"),
            odo_f("path_error_rms_m", 1000, ".2f"),
        ),
        row("final position error [mm]", _f(1000 * t["final_position_error_m"], ".2f")),
        row("odometry drift max [mm]", _f(1000 * t["odometry_drift_max_m"], ".2f")),
    ]
    return (
        '<h2 id="truth-section">Truth</h2><p>Lap '
        f"{_e(t['lap'])} of the run log against run {_e(t['run'])} of <code>{_e(t['file'])}"
        f"</code> ({_e(t['rows'])} rows): the chassis' true pose in the physics world under the "
        "emulator. The true lap ends when the true pose crosses the start gate (the line "
        "through the start pose, perpendicular to the start heading) forward after going round; "
        "an open path has no lap. Path errors are distances from the planned path; the final "
        "position error is from the plan's final position; the odometry drift is the largest "
        "distance between the odometry pose and the true pose at the same tick.</p>"
        '<table id="truth"><tr><th class="k"></th><th>truth</th>'
        f"<th>odometry (lap {_e(t['lap'])})</th></tr>" + "".join(rows) + "</table>"
    )


# Faults, saturation and telemetry losses.
def _health_section(n: dict) -> str:
    t = n["telemetry"]
    sat = ", ".join(f"{s} {v:.1f} %" for s, v in t["saturated_pct"].items())
    return (
        '<h2>Faults and telemetry</h2><table id="health">'
        f'<tr><td class="k">outcome</td><td>{_e(n["outcome"] or "unknown")}</td></tr>'
        f'<tr><td class="k">telemetry rows</td><td>{t["rows"]}</td></tr>'
        f'<tr><td class="k">telemetry frames missing</td><td>{t["ticks_missing"]}</td></tr>'
        f'<tr><td class="k">rows flagged TX_DROPPED</td><td>{t["tx_dropped_rows"]}</td></tr>'
        f'<tr><td class="k">PWM saturated (share of rows)</td><td>{_e(sat)}</td></tr>'
        "</table>"
    )


# The figures, embedded as base64 PNG data (the path figure shows the true path with truth).
def _figures_section(figures: dict[str, bytes], with_truth: bool = False) -> str:
    parts = ["<h2>Figures</h2>"]
    for name, caption in FIGURES:
        if with_truth and name == "run-path.png":
            caption = TRUE_PATH_CAPTION
        if name in figures:
            data = base64.b64encode(figures[name]).decode("ascii")
            parts.append(
                f'<figure><img alt="{_e(caption)}" data-file="{_e(name)}" '
                f'src="data:image/png;base64,{data}"><figcaption>{_e(caption)} '
                f"(<code>{_e(name)}</code>)</figcaption></figure>"
            )
    return "\n".join(parts)


# Mission, table, firmware, host and every device parameter, from the run-log header.
def _provenance_section(prov: dict, params: dict[str, int]) -> str:
    from uktool.wire.params import SPECS

    rows = "".join(
        f'<tr><td class="k">{_e(k)}</td><td class="k">{_e(v)}</td></tr>' for k, v in prov.items()
    )
    prow = []
    for name, raw in sorted(params.items()):
        spec = SPECS.get(name)
        unit = spec.unit if spec else ""
        value = spec.to_real(raw) if spec else raw
        prow.append(
            f'<tr><td class="k">{_e(name)}</td><td>{_e(format(value, "g"))}</td>'
            f'<td class="k">{_e(unit)}</td><td>{_e(raw)}</td></tr>'
        )
    return (
        '<h2>Provenance</h2><table id="provenance">' + rows + "</table>"
        '<h3>Device parameters at the start of the run</h3><table id="params"><tr>'
        '<th class="k">name</th><th>value</th><th class="k">unit</th><th>raw</th></tr>'
        + "".join(prow)
        + "</table>"
    )
