"""`uktool track calibrate-camera`: the intrinsics of a camera from photos of the printed ChArUco
board, here photos rendered through a known pinhole camera (the board's plane warped by its
homography K [r1 r2 t]); without the board in enough photos, one line and nothing written."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from uktool.track.floor import read_camera  # noqa: E402
from uktool.track.sheets import charuco_board  # noqa: E402

W, H, F = 1280, 720, 900.0
K = np.array([[F, 0, (W - 1) / 2], [0, F, (H - 1) / 2], [0, 0, 1.0]])
SQUARE_M, MARKER_M, SQUARES = 0.03, 0.022, (7, 5)
BOARD_PX_PER_M = 4000.0


# One photo of the board: rotated by `rvec`, its centre `distance_m` ahead of the camera.
def photo(
    rvec: tuple[float, float, float], offset_m: tuple[float, float], distance_m: float
) -> np.ndarray:
    board = charuco_board("4x4_50", SQUARES, SQUARE_M, MARKER_M)
    size = (
        int(SQUARES[0] * SQUARE_M * BOARD_PX_PER_M),
        int(SQUARES[1] * SQUARE_M * BOARD_PX_PER_M),
    )
    image = board.generateImage(size, marginSize=40)
    r, _ = cv2.Rodrigues(np.array(rvec, float))
    centre = np.array([size[0], size[1]]) / 2 / BOARD_PX_PER_M
    t = np.array([offset_m[0], offset_m[1], distance_m]) - r @ np.array([centre[0], centre[1], 0.0])
    to_m = np.diag([1 / BOARD_PX_PER_M, 1 / BOARD_PX_PER_M, 1.0])
    h = K @ np.column_stack([r[:, 0], r[:, 1], t]) @ to_m
    out = cv2.warpPerspective(image, h, (W, H), borderValue=200, flags=cv2.INTER_AREA)
    return out


def test_the_intrinsics_come_back_from_board_photos(tmp_path):
    # the board near every corner of the image and tilted every way: distortion is constrained
    views = [
        ((0.3, 0.2, 0.0), (0.0, 0.0), 0.35),
        ((-0.3, 0.3, 0.1), (0.12, 0.06), 0.35),
        ((0.4, -0.3, -0.1), (-0.12, 0.06), 0.35),
        ((-0.2, -0.4, 0.2), (0.12, -0.06), 0.35),
        ((0.1, 0.5, 0.0), (-0.12, -0.06), 0.35),
        ((0.5, 0.1, 0.3), (0.0, 0.07), 0.4),
        ((-0.4, 0.0, -0.2), (0.0, -0.07), 0.4),
        ((0.0, -0.5, 0.1), (0.14, 0.0), 0.4),
    ]
    paths = []
    for i, (rvec, offset, distance) in enumerate(views):
        path = tmp_path / f"board-{i}.png"
        cv2.imwrite(str(path), photo(rvec, offset, distance))
        paths.append(str(path))
    out = tmp_path / "camera.yaml"
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", "track", "calibrate-camera", *paths, "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    cam = read_camera(out)
    print(
        f"figure: calibrate-camera: fx {cam.fx_px:.1f} px (true {F}), k1 {cam.distortion[0]:+.4f}"
    )
    assert cam.fx_px == pytest.approx(F, rel=0.01) and cam.fy_px == pytest.approx(F, rel=0.01)
    assert abs(cam.distortion[0]) < 0.05 and (cam.width_px, cam.height_px) == (W, H)


def test_photos_without_the_board_are_refused_and_nothing_is_written(tmp_path):
    paths = []
    for i in range(3):
        path = tmp_path / f"blank-{i}.png"
        cv2.imwrite(str(path), np.full((H, W), 128, np.uint8))
        paths.append(str(path))
    out = tmp_path / "camera.yaml"
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", "track", "calibrate-camera", *paths, "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip() == "uktool: photos: board: the board was found in 0 of 3 photos; need 3"
    )
    assert not out.exists()
