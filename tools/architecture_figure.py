#!/usr/bin/env python3
"""Draw docs/figures/architecture.png: the data flow through uktool's packages.

Usage: architecture_figure.py ROOT

Each box is a package or a file a person keeps; each arrow is a stage of the data flow, labelled
with the command that runs it. The figure is drawn from the lists below, which name the same
packages as docs/architecture.md.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

# One colour per kind of box.
CODE = "#dbe9f6"
FILE = "#fdf2d0"
DEVICE = "#e3f1dc"
SIM = "#f3e1ee"


@dataclass(frozen=True)
class Box:
    """A box: its text, centre (x, y) in figure units and fill colour."""

    text: str
    x: float
    y: float
    fill: str
    width: float = 1.7
    height: float = 0.75


@dataclass(frozen=True)
class Arrow:
    """An arrow between two boxes, with an optional label at its middle."""

    start: str
    end: str
    label: str = ""
    dashed: bool = False


BOXES = [
    Box("mission.yaml\nrobot.yaml", 0.0, 3.0, FILE),
    Box("mission/\nload, validate", 2.1, 3.0, CODE),
    Box("planning/\nUK equation,\ndynamics/", 4.2, 3.0, CODE),
    Box("trajectory/\nfixed-point table", 6.3, 3.0, CODE),
    Box("table.ukt", 8.4, 3.0, FILE),
    Box("device/\nsession, upload,\nrun, run log", 8.4, 1.5, CODE),
    Box("wire/\nCOBS, CRC, codec,\nlink", 6.3, 1.5, CODE),
    Box("firmware/\nsrc/core + src/hal", 6.3, 0.0, DEVICE),
    Box("sim/\nemu://, simavr,\nfaulty://", 8.4, 0.0, SIM),
    Box("run.csv", 10.5, 1.5, FILE),
    Box("report/\nanalysis, HTML,\nfigures", 10.5, 3.0, CODE),
    Box("report.html", 12.6, 3.0, FILE),
    Box("calibrate/\nmotor tests, gains,\nwrites robot.yaml", 10.5, 0.0, CODE),
    Box(
        "commands/ + cli.py: one click command per stage, parse and delegate",
        6.3,
        4.4,
        CODE,
        width=8.0,
        height=0.5,
    ),
    Box("protocol/*.yaml\n(one definition)", 2.1, 0.0, FILE),
    Box("tools/\ngenerators", 4.2, 0.0, CODE),
]

ARROWS = [
    Arrow("mission.yaml\nrobot.yaml", "mission/\nload, validate", "load"),
    Arrow("mission/\nload, validate", "planning/\nUK equation,\ndynamics/", "plan"),
    Arrow("planning/\nUK equation,\ndynamics/", "trajectory/\nfixed-point table", "compile"),
    Arrow("trajectory/\nfixed-point table", "table.ukt", "write"),
    Arrow("table.ukt", "device/\nsession, upload,\nrun, run log", "upload"),
    Arrow("device/\nsession, upload,\nrun, run log", "wire/\nCOBS, CRC, codec,\nlink"),
    Arrow("wire/\nCOBS, CRC, codec,\nlink", "firmware/\nsrc/core + src/hal", "serial"),
    Arrow("wire/\nCOBS, CRC, codec,\nlink", "sim/\nemu://, simavr,\nfaulty://", "URL"),
    Arrow("device/\nsession, upload,\nrun, run log", "run.csv", "run"),
    Arrow("run.csv", "report/\nanalysis, HTML,\nfigures", "report"),
    Arrow("report/\nanalysis, HTML,\nfigures", "report.html"),
    Arrow(
        "calibrate/\nmotor tests, gains,\nwrites robot.yaml",
        "device/\nsession, upload,\nrun, run log",
    ),
    Arrow("protocol/*.yaml\n(one definition)", "tools/\ngenerators", "gen"),
    Arrow("tools/\ngenerators", "wire/\nCOBS, CRC, codec,\nlink", "generated.py", True),
    Arrow("tools/\ngenerators", "firmware/\nsrc/core + src/hal", "uk_protocol.h", True),
]


# The point where the segment from a box's centre towards (tx, ty) leaves the box.
def edge_point(box: Box, tx: float, ty: float) -> tuple[float, float]:
    dx, dy = tx - box.x, ty - box.y
    sx = (box.width / 2) / abs(dx) if dx else float("inf")
    sy = (box.height / 2) / abs(dy) if dy else float("inf")
    s = min(sx, sy)
    return box.x + dx * s, box.y + dy * s


# Draw the figure into PATH.
def draw(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    fig, ax = plt.subplots(figsize=(13.5, 5.4), dpi=110)
    by_text = {b.text: b for b in BOXES}
    for b in BOXES:
        ax.add_patch(
            FancyBboxPatch(
                (b.x - b.width / 2, b.y - b.height / 2),
                b.width,
                b.height,
                boxstyle="round,pad=0.02,rounding_size=0.08",
                fc=b.fill,
                ec="#555555",
                lw=1.0,
            )
        )
        ax.text(b.x, b.y, b.text, ha="center", va="center", fontsize=8.5)
    for a in ARROWS:
        s, e = by_text[a.start], by_text[a.end]
        x0, y0 = edge_point(s, e.x, e.y)
        x1, y1 = edge_point(e, s.x, s.y)
        ax.annotate(
            "",
            xy=(x1, y1),
            xytext=(x0, y0),
            arrowprops={
                "arrowstyle": "-|>",
                "color": "#333333",
                "lw": 1.1,
                "linestyle": "--" if a.dashed else "-",
            },
        )
        if a.label:
            ax.text(
                (x0 + x1) / 2,
                (y0 + y1) / 2 + 0.12,
                a.label,
                ha="center",
                va="bottom",
                fontsize=7.5,
                color="#1f4e79",
                style="italic",
            )
    ax.set_xlim(-1.0, 13.6)
    ax.set_ylim(-0.6, 5.0)
    ax.axis("off")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


# Entry point: draw into ROOT/docs/figures/architecture.png.
def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    out = Path(argv[1]) / "docs" / "figures" / "architecture.png"
    draw(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
