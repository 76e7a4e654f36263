"""The emulator's truth: the nominal cell perturbed by a seeded, calibration-sized error.

Services read the nominal ``config/cell.json``; the emulator simulates :class:`TrueCell`. The
differences are of the size a real calibration leaves (see :class:`sim.config.CalibrationError`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.cell import CellDescription
from sim.config import CalibrationError


def small_rotation(rotvec_rad: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues), rad."""
    v = np.asarray(rotvec_rad, dtype=float)
    th = float(np.linalg.norm(v))
    if th < 1e-15:
        return np.eye(3)
    k = v / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * K @ K


@dataclass(frozen=True)
class TrueCell:
    """What the emulator simulates where it differs from the nominal cell."""

    X_WC: np.ndarray  # true camera optical frame in W
    X_SI: np.ndarray  # true IMU mounting in S
    housing_mass_kg: float
    housing_com_S: np.ndarray  # true centre of mass of the gripper housing in S
    housing_inertia_scale: np.ndarray  # (3,) factors on the housing's principal moments
    joint_stiffness_scale: np.ndarray  # (6,) factors on the arm's nominal joint stiffness


def perturb_cell(cell: CellDescription, err: CalibrationError, rng: np.random.Generator | None) -> TrueCell:
    """Draw the truth from the nominal cell; rng None gives the nominal values exactly."""
    g = cell.gripper
    housing_com = np.array([0.0, 0.0, 0.5 * g.housing_size_m[2]])
    if rng is None:
        return TrueCell(cell.X_WC.copy(), cell.X_SI.copy(), g.housing_mass_kg, housing_com, np.ones(3), np.ones(6))
    X_WC = cell.X_WC.copy()
    X_WC[:3, 3] += rng.normal(0.0, err.camera_position_m, 3)
    X_WC[:3, :3] = small_rotation(rng.normal(0.0, np.deg2rad(err.camera_rotation_deg), 3)) @ X_WC[:3, :3]
    X_SI = cell.X_SI.copy()
    X_SI[:3, :3] = X_SI[:3, :3] @ small_rotation(rng.normal(0.0, np.deg2rad(err.imu_rotation_deg), 3))
    mass = g.housing_mass_kg * (1.0 + rng.normal(0.0, err.gripper_mass_rel))
    com = housing_com + rng.normal(0.0, err.gripper_com_m, 3)
    scale = 1.0 + rng.normal(0.0, err.gripper_inertia_rel, 3)
    # drawn last, so the draws above are those of a seed before the stiffness error existed
    k_scale = 1.0 + rng.normal(0.0, err.joint_stiffness_rel, 6)
    return TrueCell(X_WC, X_SI, float(mass), com, np.clip(scale, 0.5, 1.5), np.clip(k_scale, 0.5, 1.5))
