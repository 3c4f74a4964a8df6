"""Figures of a run against its plan: paths in the plane, wheel rates, tracking errors, PWM.

Every figure covers all laps of a run log on one continuous robot-time axis (each lap is one RUN of
the table, so its ticks start again from zero; `run_time_s` lays the laps end to end). Measured
paths are odometry; with a truth comparison, the true path of its lap is drawn beside them.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uktool.device.runlog import RunLog, metres_per_count, mps_per_q16
from uktool.planning.motion import Profile
from uktool.report.analysis import Report, path_distance
from uktool.report.truth import TruthReport

if TYPE_CHECKING:  # matplotlib itself is imported when figures are drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

WHEEL_COLORS = (("left", "tab:red"), ("right", "tab:blue"))
TRUTH_COLOR = "tab:orange"


# Write the report's PNG figures into out_dir and return their paths. `lap_reports` holds one
# Report per lap (default: `report` alone); `profile` adds the planned wheel speeds; `truth` adds
# the true path of its lap to the path and path-error figures.
def write_report_plots(
    report: Report,
    log: RunLog,
    out_dir: Path,
    profile: Profile | None = None,
    lap_reports: list[Report] | None = None,
    truth: TruthReport | None = None,
) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laps = lap_reports or [report]
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        _path_plot(plt, laps, out_dir / "run-path.png", truth),
        _rates_plot(plt, log, profile, out_dir / "run-wheel-rates.png"),
        _errors_plot(plt, log, laps, out_dir / "run-tracking-errors.png", truth),
        _pwm_plot(plt, log, out_dir / "run-pwm.png"),
    ]


# Robot time of every row (s): (tick + 1) periods into its lap, laps laid end to end (the run
# log's time_s column).
def run_time_s(log: RunLog) -> np.ndarray:
    return np.asarray(log.columns["time_s"], dtype=float)


# Metres of one wheel's travel per encoder count, and m/s per Q16.16 count-per-tick.
def wheel_scales(log: RunLog, side: str) -> tuple[float, float]:
    return metres_per_count(log.header, side), mps_per_q16(log.header, side)


# Lap boundaries as dotted vertical lines on every axes given.
def _mark_laps(axes: Iterable[Axes], log: RunLog, t: np.ndarray) -> None:
    laps = np.asarray(log.columns["lap"])
    for n in log.lap_numbers()[1:]:
        start = float(t[laps == n].min())
        for ax in axes:
            ax.axvline(start, color="0.5", ls=":", lw=1)


# Odometry path of every lap over the planned path, and the true path of one lap when given.
def _path_plot(plt: Any, laps: list[Report], path: Path, truth: TruthReport | None) -> Path:
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(laps[0].planned.x_m, laps[0].planned.y_m, "k--", lw=1, label="planned")
    shades = plt.cm.viridis(np.linspace(0.15, 0.85, len(laps)))
    for i, rep in enumerate(laps):
        label = "measured (odometry)" if len(laps) == 1 else f"lap {i + 1} (odometry)"
        ax.plot(
            rep.measured.x_m,
            rep.measured.y_m,
            color=shades[i] if len(laps) > 1 else "tab:blue",
            lw=1.5,
            label=label,
        )
    worst = max(r.path_error_max_m for r in laps)
    title = f"Path: max error {1000 * worst:.1f} mm"
    if truth is not None:
        ax.plot(
            truth.true.x_m,
            truth.true.y_m,
            color=TRUTH_COLOR,
            lw=1.5,
            label=f"lap {truth.lap} (truth, run {truth.run})",
        )
        title = (
            f"Path: max error {1000 * worst:.1f} mm odometry, "
            f"{1000 * truth.path_error_max_m:.1f} mm truth"
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


# Planned, reference (table) and measured wheel surface speeds over time, one panel per wheel.
def _rates_plot(plt: Any, log: RunLog, profile: Profile | None, path: Path) -> Path:
    t = run_time_s(log)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, (side, color) in zip(axes, WHEEL_COLORS, strict=True):
        _, mps = wheel_scales(log, side)
        if profile is not None:
            tp, vp = _planned_speed(log, profile, side)
            ax.plot(tp, vp, color="k", lw=2.5, alpha=0.25, label="planned (profile)")
        ax.plot(
            t,
            np.asarray(log.columns[f"{side}_ref_rate_q16"]) * mps,
            "--",
            color=color,
            lw=1,
            label="reference (table)",
        )
        meas = np.asarray(log.columns[f"{side}_meas_rate_q16"]) * mps
        ax.plot(t, meas, color=color, lw=0.5, alpha=0.25)
        ax.plot(
            t, _mean_per_lap(log, meas, 10), color=color, lw=1.2, label="measured (10-tick mean)"
        )
        ax.set_ylabel(f"{side} wheel [m/s]")
        ax.legend(ncol=3, fontsize=8, loc="lower center")
        ax.grid(alpha=0.3)
    _mark_laps(axes, log, t)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Wheel surface speed: planned, reference and measured")
    return _save(plt, fig, path)


# A running mean over `n` rows within each lap (the encoder quantises a single tick's rate).
def _mean_per_lap(log: RunLog, values: np.ndarray, n: int) -> np.ndarray:
    out = np.empty_like(values, dtype=float)
    laps = np.asarray(log.columns["lap"])
    for lap in log.lap_numbers():
        idx = np.nonzero(laps == lap)[0]
        cum = np.concatenate([[0.0], np.cumsum(values[idx])])
        k = np.arange(1, len(idx) + 1)
        lo = np.maximum(k - n, 0)
        out[idx] = (cum[k] - cum[lo]) / (k - lo)
    return out


# The profile's wheel speed repeated once per lap of the log, on the run-time axis.
def _planned_speed(log: RunLog, profile: Profile, side: str) -> tuple[np.ndarray, np.ndarray]:
    t = run_time_s(log)
    laps = np.asarray(log.columns["lap"])
    ts: list[np.ndarray] = []
    vs: list[np.ndarray] = []
    start = 0.0
    for n in log.lap_numbers():
        end = float(t[laps == n].max())
        keep = profile.t <= end - start
        ts.append(profile.t[keep] + start)
        vs.append(profile.wheel(side).speed_mps[keep])
        ts.append(np.array([np.nan]))
        vs.append(np.array([np.nan]))
        start = end
    return np.concatenate(ts), np.concatenate(vs)


# Tracking errors over time: wheel speed error, wheel position error, distance from the path (of
# the odometry, and of the true pose of one lap when given).
def _errors_plot(
    plt: Any, log: RunLog, laps: list[Report], path: Path, truth: TruthReport | None
) -> Path:
    t = run_time_s(log)
    fig, (ax_v, ax_x, ax_p) = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for side, color in WHEEL_COLORS:
        m_per_count, mps = wheel_scales(log, side)
        col = log.columns
        dv = np.asarray(col[f"{side}_meas_rate_q16"]) - np.asarray(col[f"{side}_ref_rate_q16"])
        dx = np.asarray(col[f"{side}_meas_counts"]) - np.asarray(col[f"{side}_ref_counts"])
        ax_v.plot(t, 1000 * dv * mps, color=color, lw=0.5, alpha=0.2)
        ax_v.plot(
            t,
            1000 * _mean_per_lap(log, dv * mps, 10),
            color=color,
            lw=1,
            label=f"{side} (10-tick mean)",
        )
        ax_x.plot(t, 1000 * dx * m_per_count, color=color, lw=1, label=side)
    lap_col = np.asarray(log.columns["lap"])
    for n, rep in zip(log.lap_numbers(), laps, strict=False):
        d = path_distance(rep.measured, rep.planned)[1:]  # [0] is the start point itself
        label = "odometry" if n == log.lap_numbers()[0] else None
        ax_p.plot(t[lap_col == n][: len(d)], 1000 * d, color="tab:green", lw=1, label=label)
    if truth is not None:
        lap_t = t[lap_col == truth.lap]
        first_tick = int(np.asarray(log.columns["tick"])[lap_col == truth.lap][0])
        start = float(lap_t[0]) - (first_tick + 1) * log.header.period_us * 1e-6
        d = path_distance(truth.true, laps[log.lap_numbers().index(truth.lap)].planned)
        ax_p.plot(
            truth.true.t_s + start,
            1000 * d,
            color=TRUTH_COLOR,
            lw=1,
            label=f"truth (lap {truth.lap}, run {truth.run})",
        )
        ax_p.legend(ncol=2, fontsize=8)
    ax_v.set_ylabel("speed error [mm/s]\n(measured − ref)")
    ax_x.set_ylabel("position error [mm]\n(measured − ref)")
    ax_p.set_ylabel("distance from\nplanned path [mm]")
    ax_p.set_xlabel("time [s]")
    for ax in (ax_v, ax_x, ax_p):
        ax.grid(alpha=0.3)
    ax_v.legend(ncol=2, fontsize=8)
    ax_x.legend(ncol=2, fontsize=8)
    _mark_laps((ax_v, ax_x, ax_p), log, t)
    ax_v.set_title("Tracking errors")
    return _save(plt, fig, path)


# PWM duty per wheel over time (±100 % is full drive; saturated rows stand out).
def _pwm_plot(plt: Any, log: RunLog, path: Path) -> Path:
    t = run_time_s(log)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for side, color in WHEEL_COLORS:
        ax.plot(
            t, np.asarray(log.columns[f"{side}_pwm"]) / 1024 * 100, color=color, lw=1, label=side
        )
    ax.axhline(100, color="0.4", lw=0.8, ls="--")
    ax.axhline(-100, color="0.4", lw=0.8, ls="--")
    _mark_laps([ax], log, t)
    ax.set_ylabel("PWM [%]")
    ax.set_xlabel("time [s]")
    ax.set_title("Motor drive (PWM duty)")
    ax.legend(ncol=2, fontsize=8)
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


# Save a figure as PNG and close it.
def _save(plt: Any, fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
