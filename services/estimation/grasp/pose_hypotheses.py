"""Grasp-pose hypotheses from the estimated inertial parameters (paper Sec. III-B, Eq. 6).

The estimated principal frame in S is X_SP = Trans(p_SC) R_SP. The CAD gives the principal frame in
the part frame, X_OP. The principal axes fix the part's orientation up to the sign of each axis; with
both R_SP and R_OP proper, the two differ by one of the proper sign flips M in
{E, Rot(x, pi), Rot(y, pi), Rot(z, pi)}, so the four hypotheses

    X_SO = Trans(p_SC) R_SP M X_OP^-1          (Eq. 6, composed with the CAD principal frame)

contain the true pose (for distinct principal moments), and X_GO = X_GS X_SO puts them in G.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.geometry.transforms import inv_X, make_X

from ..inertial.principal_axes import PrincipalAxes, principal_axes
from .part_description import PartDescription

__all__ = ["FLIPS", "PoseHypothesis", "pose_hypotheses"]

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
        M: (3, 3) the flip.
        X_SO: 4x4 pose of the part frame O in the sensor frame S (m).
        X_GO: 4x4 pose of O in the gripper frame G (the grasp pose) (m).
    """

    label: str
    M: np.ndarray
    X_SO: np.ndarray
    X_GO: np.ndarray


def _rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)))


def pose_hypotheses(
    phi_obj_S: np.ndarray | PrincipalAxes,
    part: PartDescription,
    X_GS: np.ndarray,
    symmetry_tol_rad: float = np.deg2rad(1.0),
) -> list[PoseHypothesis]:
    """The hypotheses of Eq. (6), twins under the part's symmetries merged.

    Args:
        phi_obj_S: (10,) the object's estimated parameters in S (after Eq. 4), or their principal axes.
        part: the CAD description.
        X_GS: 4x4 pose of the sensor frame S in the gripper frame G (m), from the cell calibration.
        symmetry_tol_rad: two hypotheses whose relative rotation is within this angle of one of the
            part's symmetry rotations are the same physical pose.

    Returns:
        Up to four hypotheses, in the order E, Rot(x,pi), Rot(y,pi), Rot(z,pi).
    """
    pa = phi_obj_S if isinstance(phi_obj_S, PrincipalAxes) else principal_axes(phi_obj_S)
    X_PO = inv_X(part.X_OP)
    X_GS = np.asarray(X_GS, dtype=float)
    out: list[PoseHypothesis] = []
    for label, M in FLIPS.items():
        X_SO = make_X(pa.R_SP @ M, pa.p_SC) @ X_PO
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
        out.append(PoseHypothesis(label, M, X_SO, X_GS @ X_SO))
    return out
