"""Independent collision check of a gripper pose against analytic scenes (boxes, cylinders).

Written from the geometry in world coordinates, without the vision code's footprint functions: the
open jaws come down to the tip height z - d_a, close (outer grasp) until they touch the grasped part,
and the palm sits finger_length above the tips.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.gripper import GripperGeometry
from services.vision.synthetic import Box, Cylinder, LyingCylinder


def inside(shape, xy: np.ndarray) -> np.ndarray:
    """Which points xy (N, 2) lie inside the shape's footprint."""
    if isinstance(shape, Box):
        c, s = np.cos(shape.yaw_rad), np.sin(shape.yaw_rad)
        d = xy - [shape.x_m, shape.y_m]
        lx = d[:, 0] * c + d[:, 1] * s
        ly = -d[:, 0] * s + d[:, 1] * c
        return (np.abs(lx) <= shape.size_x_m / 2) & (np.abs(ly) <= shape.size_y_m / 2)
    if isinstance(shape, Cylinder):
        r = np.hypot(xy[:, 0] - shape.x_m, xy[:, 1] - shape.y_m)
        return (r <= shape.radius_m) & (r >= shape.inner_radius_m)
    if isinstance(shape, LyingCylinder):  # its footprint: a rectangle (top height: conservative)
        c, s = np.cos(shape.yaw_rad), np.sin(shape.yaw_rad)
        d = xy - [shape.x_m, shape.y_m]
        return (np.abs(d[:, 0] * c + d[:, 1] * s) <= shape.length_m / 2) & (np.abs(-d[:, 0] * s + d[:, 1] * c) <= shape.radius_m)
    raise TypeError(shape)


def top(shape) -> float:
    if isinstance(shape, LyingCylinder):
        return shape.base_z_m + 2 * shape.radius_m
    return shape.base_z_m + shape.height_m


def top_at(shape, xy: np.ndarray) -> np.ndarray:
    """Height of the shape's upper surface at points xy (N, 2) (-inf outside its footprint)."""
    ins = inside(shape, xy)
    if isinstance(shape, LyingCylinder):
        c, s = np.cos(shape.yaw_rad), np.sin(shape.yaw_rad)
        d = xy - [shape.x_m, shape.y_m]
        lat = -d[:, 0] * s + d[:, 1] * c
        h = shape.base_z_m + shape.radius_m + np.sqrt(np.clip(shape.radius_m**2 - lat**2, 0.0, None))
    else:
        h = np.full(len(xy), top(shape))
    return np.where(ins, h, -np.inf)


def hull_inside(shape, xy: np.ndarray) -> np.ndarray:
    """inside(), with a ring's hole counted as part of it (what outer jaws close around)."""
    if isinstance(shape, Cylinder) and shape.inner_radius_m > 0:
        return np.hypot(xy[:, 0] - shape.x_m, xy[:, 1] - shape.y_m) <= shape.radius_m
    return inside(shape, xy)


def _rect(centre, ex, ey, x0, x1, y0, y1, step=0.0005):
    xs = np.arange(x0, x1 + 1e-9, step)
    ys = np.arange(y0, y1 + 1e-9, step)
    a, b = np.meshgrid(xs, ys)
    return centre + a.ravel()[:, None] * ex + b.ravel()[:, None] * ey


def collisions(pose, gripper: GripperGeometry, shapes: list, tol_m: float = 0.001, grasped: list | None = None, descent_only: bool = False) -> list[str]:
    """Names of collisions of an outer-grasp pose with the scene (empty list = collision-free).

    grasped: the shapes the jaws close on (default: the shape under the grasp centre whose top is
    the grasped surface); the closing sweep from the open jaws to the grasped part must be free.
    descent_only: only the open jaws' way down and the palm are checked (while closing, the first
    thing a jaw touches is a contact, not a collision: the check for piles where several touching
    parts may be grasped together).
    """
    c = np.array([pose.x_m, pose.y_m])
    tip = pose.z_m - pose.d_a_m
    palm = tip + gripper.finger_length_m
    if grasped is None:
        grasped = [s for s in shapes if hull_inside(s, c[None])[0] and abs(top(s) - pose.z_m) < 0.005]
    others = [s for s in shapes if s not in grasped]
    out = []
    t, w = gripper.jaw_thickness_m, gripper.jaw_width_m
    for a_deg in gripper.jaw_angles_deg:
        a = pose.phi_rad + np.deg2rad(a_deg)
        ex, ey = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
        band = _rect(c, ex, ey, 0.0, gripper.gap_max_m / 2 + t, -w / 2, w / 2)
        rho = (band - c) @ ex
        in_part = np.zeros(len(band), bool)
        for s in grasped:
            in_part |= hull_inside(s, band)
        r_contact = max(float(rho[in_part].max()) if in_part.any() else 0.0, gripper.gap_min_m / 2)
        if descent_only:
            r_contact = gripper.gap_max_m / 2
        sweep = band[(rho >= r_contact + 1e-4)]
        for k, s in enumerate(others):
            if top_at(s, sweep).max(initial=-np.inf) > tip + tol_m:
                out.append(f"jaw {a_deg:.0f} hits shape {k} ({type(s).__name__}, top {top(s):.3f} m > tip {tip:.3f} m)")
    x_g = np.array([np.cos(pose.phi_rad), np.sin(pose.phi_rad)])
    y_g = np.array([-x_g[1], x_g[0]])
    palm_pts = _rect(c, x_g, y_g, -gripper.palm_x_m / 2, gripper.palm_x_m / 2, -gripper.palm_y_m / 2, gripper.palm_y_m / 2, 0.001)
    for k, s in enumerate(shapes):
        if top_at(s, palm_pts).max(initial=-np.inf) > palm + tol_m:
            out.append(f"palm hits shape {k} ({type(s).__name__}, top {top(s):.3f} m > palm {palm:.3f} m)")
    return out
