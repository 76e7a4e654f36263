"""Helpers for the vision tests: analytic scenes in the default cell, Kinect frames, angle errors."""

import numpy as np

from services.vision.algorithm.cell_model import CellModel
from services.vision.synthetic import cell_shapes, render_depth
from sim.sensors.kinect import KinectDepthModel


def scene_depth(cell: CellModel, wall_height_m: float, parts: list) -> tuple[np.ndarray, list]:
    """Noise-free depth of the parts in the cell, and the full shape list (parts + walls + markers)."""
    shapes = cell_shapes(cell, wall_height_m) + list(parts)
    return render_depth(cell.camera, cell.X_WC, shapes), shapes


def kinect_frames(cell: CellModel, depth_m: np.ndarray, seed: int, n: int = 3, t0_ns: int = 0) -> list[np.ndarray]:
    model = KinectDepthModel(cell.camera, seed=seed)
    return [model.apply(depth_m, t0_ns + k * 33_333_333) for k in range(n)]


def angle_err_deg(a_rad: float, b_rad: float, period_rad: float = np.pi) -> float:
    d = (a_rad - b_rad + period_rad / 2) % period_rad - period_rad / 2
    return abs(float(np.degrees(d)))
