"""Depth frame validation and n-frame averaging with invalid pixels excluded per pixel.

Frames arrive as the Kinect driver publishes them (uint16 millimetres, 0 = invalid) or, from tests and
tools, as float depth in metres (0 = invalid). Averaging keeps the per-pixel sum and the count of
valid samples, so an invalid sample never pulls a mean towards 0 and low-resolution images can be
formed from the same sums (a proper mean over all valid samples in a block).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class AveragedDepth:
    """Sum of valid depth samples (mm, float32) and their count (float32) per pixel."""

    sum_mm: np.ndarray
    count: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.sum_mm.shape

    def depth_m(self, rows: slice = slice(None), cols: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(depth in m, valid mask) of a region (whole image by default)."""
        s = self.sum_mm[rows, cols]
        c = self.count[rows, cols]
        valid = c > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(valid, s / np.maximum(c, 1.0) * np.float32(1e-3), np.float32(0.0))
        return d, valid

    def downsample(self, factor: int) -> tuple[np.ndarray, np.ndarray]:
        """(depth in m, valid mask) at 1/factor resolution: the mean of all valid samples in each block."""
        h, w = self.shape
        if factor == 1:
            return self.depth_m()
        size = (w // factor, h // factor)
        hh, ww = size[1] * factor, size[0] * factor
        s = cv2.resize(self.sum_mm[:hh, :ww], size, interpolation=cv2.INTER_AREA)
        c = cv2.resize(self.count[:hh, :ww], size, interpolation=cv2.INTER_AREA)
        valid = c > 1e-6
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(valid, s / np.maximum(c, 1e-6) * np.float32(1e-3), np.float32(0.0))
        return d.astype(np.float32), valid


def check_frames(frames: list[np.ndarray], shape: tuple[int, int]) -> str:
    """Empty string if the frames can be used, else the reason they cannot (never raises)."""
    if len(frames) == 0:
        return "no frames"
    for i, f in enumerate(frames):
        if not isinstance(f, np.ndarray):
            return f"frame {i} is not an array"
        if f.shape != tuple(shape):
            return f"frame {i} has shape {f.shape}, expected {tuple(shape)}"
        if f.dtype.kind == "f":
            if not np.isfinite(f).all():
                return f"frame {i} contains NaN or inf"
        elif f.dtype != np.uint16:
            return f"frame {i} has dtype {f.dtype}, expected uint16 mm or float m"
    if all(not f.any() for f in frames):
        return "all frames are zero (no valid depth)"
    return ""


def average_frames(frames: list[np.ndarray]) -> AveragedDepth:
    """Per-pixel sum and count of valid samples over frames (uint16 mm or float m, 0 = invalid)."""
    acc = np.zeros(frames[0].shape, dtype=np.float32)
    cnt = np.zeros(frames[0].shape, dtype=np.float32)
    for f in frames:
        if f.dtype.kind == "f":
            f_mm = (f * 1000.0).astype(np.float32)
            f_mm[~(f > 0)] = 0.0
        else:
            f_mm = f
        cv2.accumulate(f_mm, acc)
        cv2.accumulate((f_mm > 0).view(np.uint8), cnt)
    return AveragedDepth(acc, cnt)
