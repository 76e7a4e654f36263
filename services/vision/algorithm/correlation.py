"""Height image at search resolution and its correlation C with the scaled gripper kernel K'_G."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.vision.algorithm.calibration import DepthCorrection
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.frames import AveragedDepth


@dataclass(frozen=True)
class SearchImage:
    """Corrected depth and height above the bin floor at 1/factor resolution (m), with validity."""

    factor: int
    depth_m: np.ndarray
    height_m: np.ndarray
    valid: np.ndarray

    def to_full(self, row: float, col: float) -> tuple[float, float]:
        """Search-image (row, col) -> full-resolution pixel coordinates (u, v)."""
        f = self.factor
        return col * f + (f - 1) / 2.0, row * f + (f - 1) / 2.0


class SearchImageBuilder:
    """Precomputes per-pixel geometry of the search resolution for one cell model."""

    def __init__(self, cell: CellModel, factor: int):
        self.cell = cell
        self.factor = factor
        self.gain, self.h0 = cell.height_gain(factor)
        cam = cell.camera
        h, w = cam.height // factor, cam.width // factor
        self.u = (np.arange(w) * factor + (factor - 1) / 2.0).astype(np.float32)[None, :]
        self.v = (np.arange(h) * factor + (factor - 1) / 2.0).astype(np.float32)[:, None]

    def build(self, avg: AveragedDepth, correction: DepthCorrection) -> SearchImage:
        depth, valid = avg.downsample(self.factor)
        depth = correction.apply(self.cell.camera, depth, self.u, self.v).astype(np.float32)
        height = np.where(valid, np.float32(self.h0) + depth * self.gain, np.float32(0.0))
        return SearchImage(self.factor, depth, height.astype(np.float32), valid)


def correlate(height_m: np.ndarray, valid: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """C = height (invalid pixels set to the floor, 0 m) correlated with kernel (same size, m).

    The kernel's + and - parts each sum to 1, so C is the mean height of the centre region minus the
    mean height of the jaw annulus. Borders replicate the edge pixels. Invalid pixels at search
    resolution are blocks with no valid sample at all; they are rare (shadows are a few pixels wide).
    """
    img = height_m if valid.all() else np.where(valid, height_m, np.float32(0.0))
    return cv2.filter2D(img, cv2.CV_32F, kernel, borderType=cv2.BORDER_REPLICATE)
