"""What a person prints for the tracker: the robot's marker, the floor markers, a ChArUco board.

Each marker is drawn at its true size on its own page (A4) with its id, its side and a 50 mm
scale bar to check the printer did not scale it; the board for calibrate-camera likewise.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

A4_IN = (8.27, 11.69)
MM_PER_IN = 25.4


@dataclass(frozen=True)
class Sheet:
    """One page: its title, the image to print (grey, 0..255) and its printed width, mm."""

    title: str
    image: np.ndarray
    width_mm: float


# The ArUco dictionary object for a name of uktool.track.model.DICTIONARIES.
def aruco_dictionary(name: str):
    import cv2

    table = {
        "4x4_50": cv2.aruco.DICT_4X4_50,
        "5x5_100": cv2.aruco.DICT_5X5_100,
        "6x6_250": cv2.aruco.DICT_6X6_250,
    }
    return cv2.aruco.getPredefinedDictionary(table[name])


# One marker's page: the black square of `size_mm` (its white margin is the page).
def marker_sheet(dictionary: str, marker_id: int, size_mm: float, title: str) -> Sheet:
    import cv2

    image = cv2.aruco.generateImageMarker(aruco_dictionary(dictionary), marker_id, 600)
    return Sheet(f"{title}: id {marker_id}, {size_mm:g} mm", image, size_mm)


# The ChArUco board calibrate-camera looks for (squares across and down, their side, the
# markers' side, both in m).
def charuco_board(dictionary: str, squares: tuple[int, int], square_m: float, marker_m: float):
    import cv2

    return cv2.aruco.CharucoBoard(squares, square_m, marker_m, aruco_dictionary(dictionary))


# The ChArUco board's page.
def charuco_sheet(
    dictionary: str, squares: tuple[int, int], square_mm: float, marker_mm: float
) -> Sheet:
    board = charuco_board(dictionary, squares, square_mm / 1000, marker_mm / 1000)
    px = 60
    image = board.generateImage((squares[0] * px, squares[1] * px))
    title = f"ChArUco {squares[0]}x{squares[1]}, squares {square_mm:g} mm, markers {marker_mm:g} mm"
    return Sheet(title, image, squares[0] * square_mm)


# Write the sheets as one PDF (a page each) or, for .png/.svg, one file per sheet; the paths.
def write_sheets(sheets: list[Sheet], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    def page(sheet: Sheet):
        fig = plt.figure(figsize=A4_IN)
        w_in = sheet.width_mm / MM_PER_IN
        h_in = w_in * sheet.image.shape[0] / sheet.image.shape[1]
        left = (A4_IN[0] - w_in) / 2
        ax = fig.add_axes(
            (left / A4_IN[0], 0.55 - h_in / A4_IN[1] / 2, w_in / A4_IN[0], h_in / A4_IN[1])
        )
        ax.imshow(sheet.image, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        ax.set_axis_off()
        bar = fig.add_axes(
            (1 / A4_IN[0], 1.2 / A4_IN[1], (50 / MM_PER_IN) / A4_IN[0], 0.05 / A4_IN[1])
        )
        bar.set_facecolor("black")
        bar.set_xticks([])
        bar.set_yticks([])
        fig.text(1 / A4_IN[0], 0.7 / A4_IN[1], "50 mm: check the print is not scaled", fontsize=9)
        fig.text(0.5, 0.93, sheet.title, ha="center", fontsize=14)
        return fig

    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".pdf":
        tmp = out.with_name(out.name + ".tmp")
        with PdfPages(tmp) as pdf:
            for sheet in sheets:
                fig = page(sheet)
                pdf.savefig(fig)
                plt.close(fig)
        tmp.replace(out)
        return [out]
    paths = []
    for i, sheet in enumerate(sheets, 1):
        path = out.with_name(f"{out.stem}-{i}{out.suffix}")
        fig = page(sheet)
        fig.savefig(path, dpi=300)
        plt.close(fig)
        paths.append(path)
    return paths
