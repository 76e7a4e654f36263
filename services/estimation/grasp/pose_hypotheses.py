"""Grasp-pose hypotheses from the estimated inertial parameters (paper Sec. III-B, Eq. 6).

The estimated principal frame in S is X_SP = Trans(p_SC) R_SP. The CAD gives the principal frame in
the part frame, X_OP. The principal axes fix the part's orientation up to the sign of each axis; with
both R_SP and R_OP proper, the two differ by one of the proper sign flips M in
{E, Rot(x, pi), Rot(y, pi), Rot(z, pi)}, so the four hypotheses

    X_SO = Trans(p_SC) R_SP M X_OP^-1          (Eq. 6, composed with the CAD principal frame)

contain the true pose (for distinct principal moments), and X_GO = X_GS X_SO puts them in G.

Nearly equal moments (Fig. 5c): the two axes of the pair are then ill-determined, any rotation about
the third axis being about as likely. With ``degenerate_rel_gap`` and ``n_about_axis`` the
hypotheses are extended by rotations about the distinct axis in steps of pi / n_about_axis (with
the flips this covers the full circle), to be told apart by the geometry or the depth image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.geometry.transforms import inv_X, make_X

from ..inertial.principal_axes import PrincipalAxes, principal_axes
from .part_description import PartDescription

__all__ = ["FLIPS", "PoseHypothesis", "degenerate_axis", "pose_hypotheses"]

# The proper sign flips of Eq. (6): Rot(x, pi) = diag(1, -1, -1) and so on.
FLIPS: dict[str, np.ndarray] = {
    "E": np.diag([1.0, 1.0, 1.0]),
    "Rot(x,pi)": np.diag([1.0, -1.0, -1.0]),
    "Rot(y,pi)": np.diag([-1.0, 1.0, -1.0]),
    "Rot(z,pi)": np.diag([-1.0, -1.0, 1.0]),
}


@dataclass(frozen=True)
class PoseHypothesis:
    """One pose hypothesis of the part.

    Attributes:
        label: which M of Eq. (6) ("E", "Rot(x,pi)", ...); merged symmetric twins join with "|".
        M: (3, 3) the rotation applied in the principal frame: the flip M, or for nearly equal
            moments the flip preceded by a rotation about the distinct axis.
        X_SO: 4x4 pose of the part frame O in the sensor frame S (m).
        X_GO: 4x4 pose of O in the gripper frame G (the grasp pose) (m).
    """

    label: str
    M: np.ndarray
    X_SO: np.ndarray
    X_GO: np.ndarray


def _rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)))


def _axis_rotation(axis: int, angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def degenerate_axis(moments_kgm2: np.ndarray, rel_gap: float) -> int | None:
    """Index of the distinct principal axis if exactly one pair of moments (ascending) lies within
    ``rel_gap`` * I3 of each other, else None."""
    I1, I2, I3 = moments_kgm2
    low, high = (I2 - I1) < rel_gap * I3, (I3 - I2) < rel_gap * I3
    if low and not high:
        return 2
    if high and not low:
        return 0
    return None


def pose_hypotheses(
    phi_obj_S: np.ndarray | PrincipalAxes,
    part: PartDescription,
    X_GS: np.ndarray,
    symmetry_tol_rad: float = np.deg2rad(1.0),
    degenerate_rel_gap: float = 0.0,
    n_about_axis: int = 6,
) -> list[PoseHypothesis]:
    """The hypotheses of Eq. (6), twins under the part's symmetries merged.

    Args:
        phi_obj_S: (10,) the object's estimated parameters in S (after Eq. 4), or their principal axes.
        part: the CAD description.
        X_GS: 4x4 pose of the sensor frame S in the gripper frame G (m), from the cell calibration.
        symmetry_tol_rad: two hypotheses whose relative rotation is within this angle of one of the
            part's symmetry rotations are the same physical pose.
        degenerate_rel_gap: two estimated moments closer than this fraction of I3 count as equal
            (0: never); then ``n_about_axis`` rotations about the distinct axis are tried.
        n_about_axis: steps per half turn about the distinct axis for nearly equal moments.

    Returns:
        Up to four hypotheses, in the order E, Rot(x,pi), Rot(y,pi), Rot(z,pi); with nearly equal
        moments up to 4 n_about_axis, labelled "M@<deg>".
    """
    pa = phi_obj_S if isinstance(phi_obj_S, PrincipalAxes) else principal_axes(phi_obj_S)
    X_PO = inv_X(part.X_OP)
    X_GS = np.asarray(X_GS, dtype=float)
    axis = degenerate_axis(pa.moments_kgm2, degenerate_rel_gap) if degenerate_rel_gap > 0 else None
    candidates: list[tuple[str, np.ndarray, np.ndarray]] = []
    for label, M in FLIPS.items():
        if axis is None:
            candidates.append((label, M, M))
            continue
        for k in range(n_about_axis):
            angle = k * np.pi / n_about_axis
            candidates.append((f"{label}@{np.rad2deg(angle):.0f}", M, _axis_rotation(axis, angle) @ M))
    out: list[PoseHypothesis] = []
    for label, M, R_PP in candidates:
        X_SO = make_X(pa.R_SP @ R_PP, pa.p_SC) @ X_PO
        twin = None
        for i, h in enumerate(out):
            R_rel = h.X_SO[:3, :3].T @ X_SO[:3, :3]  # rotation in O axes, about the shared COM
            if any(_rotation_angle(R_rel @ Rs.T) < symmetry_tol_rad for Rs in part.symmetry_rotations_O):
                twin = i
                break
        if twin is not None:
            h = out[twin]
            out[twin] = PoseHypothesis(h.label + "|" + label, h.M, h.X_SO, h.X_GO)
            continue
        out.append(PoseHypothesis(label, R_PP, X_SO, X_GS @ X_SO))
    return out
