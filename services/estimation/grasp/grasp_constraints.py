"""Pruning hypotheses by the gripper's jaw geometry, the grasp type and the part's CAD geometry.

Gripper frame G (see ``binpick.cell.gripper``): z_G the approach direction out of the gripper, x_G
the closing direction, origin at the TCP between the jaw tips; the jaws span z_G in
[-finger_length, 0], the palm lies at z_G = -finger_length.

* **inner grasp**: the jaws open inside a bore and centre it on the TCP axis: some bore's axis is
  parallel to z_G, its centre lies on the z_G axis, it overlaps the jaws along z_G, and its diameter
  fits the jaws' opening range (gap + 2 jaw thickness = diameter);
* **outer grasp**: the jaws close on the part along x_G: the part's points in the jaws' slab are
  centred on the TCP and their width along x_G fits the opening range (or the measured gap);
* **palm**: no part point above the jaws inside the palm's rectangle.

Each check returns a likelihood in (0, 1] (Gaussian in the residuals, scaled by the tolerances) or
0 for a violation beyond ``hard_sigma`` standard deviations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.gripper import GripperGeometry
from binpick.geometry.transforms import apply_X

from .part_description import GraspType, PartDescription

__all__ = [
    "GraspTolerances",
    "GraspCheck",
    "check_inner_grasp",
    "check_outer_grasp",
    "check_palm_clearance",
    "check_grasp",
]


@dataclass(frozen=True)
class GraspTolerances:
    """Standard deviations of the residuals expected from estimation errors (m, rad).

    Attributes:
        radial_m: offset of the bore centre / part centre from the TCP axis.
        tilt_rad: angle between the bore axis and z_G.
        gap_m: mismatch between the part's width (or bore) and the jaw gap.
        depth_m: how far the part may reach beyond the jaws or into the palm.
        hard_sigma: residuals beyond this many standard deviations prune the hypothesis.
    """

    radial_m: float = 0.005
    tilt_rad: float = np.deg2rad(5.0)
    gap_m: float = 0.003
    depth_m: float = 0.003
    hard_sigma: float = 4.0


@dataclass(frozen=True)
class GraspCheck:
    """Outcome of a check: likelihood in [0, 1] (0: pruned) and a short reason."""

    likelihood: float
    reason: str

    @property
    def feasible(self) -> bool:
        return self.likelihood > 0.0


def _gauss(residuals_sigma: np.ndarray, hard_sigma: float) -> float:
    r = np.asarray(residuals_sigma, dtype=float)
    if np.any(np.abs(r) > hard_sigma):
        return 0.0
    return float(np.exp(-0.5 * np.sum(r * r)))


def _outside(x: float, lo: float, hi: float) -> float:
    """Distance of x outside [lo, hi] (0 inside)."""
    return max(lo - x, 0.0, x - hi)


def check_inner_grasp(
    X_GO: np.ndarray,
    part: PartDescription,
    gripper: GripperGeometry,
    tol: GraspTolerances = GraspTolerances(),
    jaw_gap_m: float | None = None,
) -> GraspCheck:
    """Is there a bore the open jaws can hold in this pose? The best bore's likelihood.

    Args:
        X_GO: 4x4 hypothesis of the part frame in G.
        part: CAD data with its bores.
        gripper: jaw geometry.
        tol: tolerances.
        jaw_gap_m: the jaws' inner gap at the grasp if the gripper measures it; else only the
            opening range is used.
    """
    if not part.bores:
        return GraspCheck(0.0, "inner grasp but the part has no bore")
    t = gripper.jaw_thickness_m
    best = GraspCheck(0.0, "no bore on the TCP axis")
    for i, b in enumerate(part.bores):
        p_G = apply_X(X_GO, b.p_O)
        a_G = X_GO[:3, :3] @ b.axis_O
        tilt = float(np.arccos(min(1.0, abs(a_G[2]))))
        radial = float(np.hypot(p_G[0], p_G[1]))
        # The bore spans z in [p_z - L/2, p_z + L/2] and must overlap the jaws [-finger_length, 0].
        half = 0.5 * b.length_m
        overlap = min(p_G[2] + half, 0.0) - max(p_G[2] - half, -gripper.finger_length_m)
        depth_short = max(0.0, -overlap)
        gap_needed = b.diameter_m - 2.0 * t
        if jaw_gap_m is not None:
            gap_res = gap_needed - jaw_gap_m
        else:
            gap_res = _outside(gap_needed, gripper.gap_min_m, gripper.gap_max_m)
        lik = _gauss(
            [radial / tol.radial_m, tilt / tol.tilt_rad, depth_short / tol.depth_m, gap_res / tol.gap_m],
            tol.hard_sigma,
        )
        if lik > best.likelihood:
            best = GraspCheck(
                lik, f"bore {i}: radial {radial * 1e3:.1f} mm, tilt {np.rad2deg(tilt):.1f} deg"
            )
    return best


def check_outer_grasp(
    X_GO: np.ndarray,
    part: PartDescription,
    gripper: GripperGeometry,
    tol: GraspTolerances = GraspTolerances(),
    jaw_gap_m: float | None = None,
) -> GraspCheck:
    """Do the closed jaws hold the part in this pose: part centred between them, width in range?

    Uses the part's sample points within the jaws' slab (|y_G| <= jaw width / 2, z_G in
    [-finger_length, 0]). Arguments as :func:`check_inner_grasp`.
    """
    pts = apply_X(X_GO, part.sample_points_O)
    if pts.shape[0] == 0:
        return GraspCheck(0.0, "outer grasp needs the part's sample points")
    slab = (np.abs(pts[:, 1]) <= 0.5 * gripper.jaw_width_m) & (pts[:, 2] <= tol.depth_m) & (
        pts[:, 2] >= -gripper.finger_length_m
    )
    if not np.any(slab):
        return GraspCheck(0.0, "no part material between the jaws")
    x = pts[slab, 0]
    lo, hi = float(x.min()), float(x.max())
    width = hi - lo
    centre = 0.5 * (lo + hi)
    if jaw_gap_m is not None:
        gap_res = width - jaw_gap_m
    else:
        gap_res = _outside(width, gripper.gap_min_m, gripper.gap_max_m)
    lik = _gauss([centre / tol.radial_m, gap_res / tol.gap_m], tol.hard_sigma)
    return GraspCheck(lik, f"width {width * 1e3:.1f} mm, centre offset {centre * 1e3:.1f} mm")


def check_palm_clearance(
    X_GO: np.ndarray,
    part: PartDescription,
    gripper: GripperGeometry,
    tol: GraspTolerances = GraspTolerances(),
) -> GraspCheck:
    """No part point may lie behind the palm plane within the palm's rectangle (1 if none)."""
    pts = apply_X(X_GO, part.sample_points_O)
    if pts.shape[0] == 0:
        return GraspCheck(1.0, "no sample points: palm not checked")
    under_palm = (np.abs(pts[:, 0]) <= 0.5 * gripper.palm_x_m) & (np.abs(pts[:, 1]) <= 0.5 * gripper.palm_y_m)
    if not np.any(under_palm):
        return GraspCheck(1.0, "clear of the palm")
    penetration = max(0.0, -gripper.finger_length_m - float(pts[under_palm, 2].min()))
    lik = _gauss([penetration / tol.depth_m], tol.hard_sigma)
    return GraspCheck(lik, f"palm penetration {penetration * 1e3:.1f} mm")


def check_grasp(
    X_GO: np.ndarray,
    part: PartDescription,
    gripper: GripperGeometry,
    grasp_type: GraspType,
    tol: GraspTolerances = GraspTolerances(),
    jaw_gap_m: float | None = None,
) -> dict[str, GraspCheck]:
    """All geometric checks of one hypothesis: {"grasp": ..., "palm": ...}."""
    if grasp_type is GraspType.INNER:
        g = check_inner_grasp(X_GO, part, gripper, tol, jaw_gap_m)
    else:
        g = check_outer_grasp(X_GO, part, gripper, tol, jaw_gap_m)
    return {"grasp": g, "palm": check_palm_clearance(X_GO, part, gripper, tol)}
