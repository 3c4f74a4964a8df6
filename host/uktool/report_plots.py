"""Figures of a run against its plan: paths in the plane, wheel rates, tracking errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uktool.report import Report
from uktool.runlog import RunLog


# Write the report's PNG figures into out_dir and return their paths.
def write_report_plots(report: Report, log: RunLog, out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    return [_path_plot(plt, report, out_dir / "run-path.png"),
            _rates_plot(plt, log, out_dir / "run-wheel-rates.png")]


# Odometry path over the planned path.
def _path_plot(plt, report: Report, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(report.planned.x_m, report.planned.y_m, "k--", lw=1, label="planned")
    ax.plot(report.measured.x_m, report.measured.y_m, "tab:blue", lw=1.5,
            label="measured (odometry)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Path: max error {1000 * report.path_error_max_m:.1f} mm")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


# Reference and measured wheel surface speeds, and PWM, over time.
def _rates_plot(plt, log: RunLog, path: Path) -> Path:
    h = log.header
    mps = 2 * math.pi * h.wheel_radius_m / h.counts_per_rev / (h.period_us * 1e-6) / 65536.0
    t = (np.asarray(log.columns["tick"]) + 1) * h.period_us * 1e-6
    fig, (ax, axp) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for side, color in (("left", "tab:red"), ("right", "tab:blue")):
        ax.plot(t, np.asarray(log.columns[f"{side}_ref_rate_q16"]) * mps, "--", color=color,
                lw=1, label=f"{side} reference")
        ax.plot(t, np.asarray(log.columns[f"{side}_meas_rate_q16"]) * mps, color=color, lw=1,
                label=f"{side} measured")
        axp.plot(t, np.asarray(log.columns[f"{side}_pwm"]) / 1024 * 100, color=color, lw=1)
    ax.set_ylabel("wheel speed [m/s]")
    ax.legend(ncol=2, fontsize=8)
    ax.grid(alpha=0.3)
    axp.set_ylabel("PWM [%]")
    axp.set_xlabel("time [s]")
    axp.grid(alpha=0.3)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
