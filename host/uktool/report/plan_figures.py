"""Figures of a profile (matplotlib, Agg): wheel speeds, wheel paths, constraint residuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uktool.planning.motion import Profile

COLOURS = {"left": "tab:red", "right": "tab:blue"}  # the paper's Fig. 6/7 colours


# Wheel forward speeds against time (the paper's Fig. 6).
def _speeds(ax, profile: Profile) -> None:
    for side in ("left", "right"):
        ax.plot(profile.t, profile.wheel(side).speed_mps, color=COLOURS[side], label=side)
    lo = min(profile.left.speed_mps.min(), profile.right.speed_mps.min())
    hi = max(profile.left.speed_mps.max(), profile.right.speed_mps.max())
    pad = max(0.1 * (hi - lo), 0.01)
    ax.set_ylim(min(lo - pad, 0.0), hi + pad)
    ax.set(xlabel="time (s)", ylabel="wheel speed (m/s)", title="Wheel speeds")
    ax.grid(True, alpha=0.3)
    ax.legend()


# Wheel contact paths in the plane (the paper's Fig. 7).
def _paths(ax, profile: Profile) -> None:
    for side in ("left", "right"):
        xy = profile.wheel_paths_m[side]
        ax.plot(xy[:, 0], xy[:, 1], color=COLOURS[side], label=side)
        ax.plot(xy[0, 0], xy[0, 1], "o", color=COLOURS[side])
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Wheel paths (dots: start)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend()


# |φ| and |φ'| of every constraint on a log scale (the paper's Fig. 8).
def _residuals(ax, profile: Profile) -> None:
    floor = 1e-18
    for i, name in enumerate(profile.residual_names):
        pos = profile.residual_pos[:, i]
        if not np.isnan(pos).all():
            ax.semilogy(profile.t, np.abs(pos) + floor, label=f"|φ| {name}")
        ax.semilogy(
            profile.t, np.abs(profile.residual_vel[:, i]) + floor, "--", label=f"|φ'| {name}"
        )
    ax.set(
        xlabel="time (s)",
        ylabel="constraint error (SI units)",
        title="Errors in satisfying the constraints",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))


# Write the three figures as PNG files in out_dir; returns their paths.
def write_plots(profile: Profile, out_dir: str | Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw in (
        ("wheel_speeds", _speeds),
        ("wheel_paths", _paths),
        ("constraint_errors", _residuals),
    ):
        fig, ax = plt.subplots(figsize=(10 if draw is _residuals else 8, 5), dpi=100)
        draw(ax, profile)
        fig.suptitle(f"{profile.model} model", fontsize="small")
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written
