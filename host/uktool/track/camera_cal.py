"""`uktool track calibrate-camera PHOTOS...`: the camera's intrinsics and lens distortion from a
few photos of the printed ChArUco board (`uktool markers --charuco`), with OpenCV's calibration.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uktool.errors import InputError
from uktool.track.model import Camera

MIN_PHOTOS = 3
MIN_CORNERS = 8  # board corners a photo must show to count


@dataclass(frozen=True)
class Calibration:
    """The fitted camera, the rms reprojection error and how many photos were used."""

    camera: Camera
    rms_px: float
    photos_used: int


# Fit the camera from photos of the board (squares across and down, square and marker sides, m).
def calibrate_camera(
    photos: list[Path], dictionary: str, squares: tuple[int, int], square_m: float, marker_m: float
) -> Calibration:
    import cv2

    from uktool.track.sheets import charuco_board

    board = charuco_board(dictionary, squares, square_m, marker_m)
    detector = cv2.aruco.CharucoDetector(board)
    objects, images, size = [], [], None
    for photo in photos:
        image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise InputError(str(photo), "image", "not an image OpenCV can read")
        if size is None:
            size = (image.shape[1], image.shape[0])
        elif size != (image.shape[1], image.shape[0]):
            raise InputError(
                str(photo),
                "image",
                f"is {image.shape[1]}x{image.shape[0]}, the first photo {size[0]}x{size[1]}",
            )
        corners, ids, _, _ = detector.detectBoard(image)
        if ids is None or len(ids) < MIN_CORNERS:
            continue
        obj, img = board.matchImagePoints(corners, ids)
        objects.append(obj)
        images.append(img)
    if len(objects) < MIN_PHOTOS or size is None:
        raise InputError(
            "photos",
            "board",
            f"the board was found in {len(objects)} of {len(photos)} photos; need {MIN_PHOTOS}",
        )
    rms, k, dist, _, _ = cv2.calibrateCamera(objects, images, size, None, None)
    d = np.ravel(dist)[:5]
    camera = Camera(
        size[0],
        size[1],
        float(k[0, 0]),
        float(k[1, 1]),
        float(k[0, 2]),
        float(k[1, 2]),
        (float(d[0]), float(d[1]), float(d[2]), float(d[3]), float(d[4])),
    )
    return Calibration(camera, float(rms), len(objects))
