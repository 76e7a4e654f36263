"""The grasp pose at the switch: pose hypotheses (Eq. 6), pruned and scored, the chosen one, and the
place pose that puts the part into the feeder (paper Sec. III-B/C).

The inner grasp fixes all but two DoFs (Sec. IV-B): a bore on the TCP axis, its axis along z_G.
The checks use the jaw geometry and the measured jaw gap; for the piston rod the flips that leave a
bore off the TCP axis are pruned, and the Rot(x, pi) twins (the rod's symmetry) merge, so one
hypothesis survives.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.gripper import GripperGeometry
from binpick.cell.parts import load_part
from binpick.geometry.transforms import inv_X
from services.estimation.grasp import (
    GraspType,
    NoFeasibleHypothesisError,
    PartDescription,
    ScoredHypothesis,
    VisualEvidence,
    pose_hypotheses,
    score_hypotheses,
)
from services.estimation.setpoint import GraspHypothesisOut, GraspPoseOut

from .inner_grasp_fit import fit_inner_grasp
from .inner_grasp_gap import grasp_pose_from_com_and_gap

# The parts catalogue carries no symmetries yet: rotations about the COM (in O axes) that map a
# known part onto itself. The rod is symmetric about its long axis x_O (the COM lies on it).
PART_SYMMETRIES: dict[str, tuple[np.ndarray, ...]] = {"piston_rod": (np.diag([1.0, -1.0, -1.0]),)}


def known_part_description(name: str) -> PartDescription:
    """The CAD description of a known part from config/parts/<name>.json with its symmetries."""
    return PartDescription.from_cad(load_part(name), symmetry_rotations_O=PART_SYMMETRIES.get(name, ()))


def bore_sides(name: str) -> int:
    """Side count of the part's bores as built (the CAD's ring of flat segments), 0 for round bores."""
    return int(load_part(name).geometry.get("ring_segments", 0))


@dataclass(frozen=True)
class GraspPoseChoice:
    """The chosen grasp pose X_GO (4x4, m), the scored survivors, and the message to publish."""

    X_GO: np.ndarray
    scored: list[ScoredHypothesis]
    out: GraspPoseOut


def choose_grasp_pose(
    phi_obj_S: np.ndarray,
    cov_obj: np.ndarray | None,
    part: PartDescription,
    X_GS: np.ndarray,
    gripper: GripperGeometry,
    jaw_gap_m: float | None,
    skld: float,
    grasp_type: GraspType = GraspType.INNER,
    visual: VisualEvidence | None = None,
    degenerate_rel_gap: float = 0.15,
    n_about_axis: int = 12,
    bore_sides: int | None = None,
) -> GraspPoseChoice:
    """Hypotheses of Eq. (6) from phi_obj (10,) in S, pruned by the grasp checks (and the depth
    image's region features when given); the best survivor is the grasp pose. For an inner grasp
    it is levelled about the distinct axis (:func:`level_about_long_axis`) and, with ``cov_obj``
    given, refined by the constrained fit of :mod:`.inner_grasp_fit`; the refined pose is published
    as an extra hypothesis "<label>+level(+fit)", the chosen one.

    With ``bore_sides`` given (0: round bores) and the jaw gap known, an inner grasp's pose is
    instead set from the centre of mass and the jaw gap (:mod:`.inner_grasp_gap`; the flip and the
    sign of the bore's offset from the best hypothesis), published as "<label>+com+gap".

    Raises:
        NoFeasibleHypothesisError: every hypothesis was pruned, or the side of the bore's offset is
            not yet decided (estimate more).
    """
    # The rod's two larger moments lie within 7 % of each other (Fig. 5c): the roll about the distinct
    # axis is ill-determined early on, so rotations about it are tried and the grasp checks choose.
    hyps = pose_hypotheses(phi_obj_S, part, X_GS, degenerate_rel_gap=degenerate_rel_gap, n_about_axis=n_about_axis)
    scored = score_hypotheses(hyps, part, gripper, grasp_type, visual=visual, jaw_gap_m=jaw_gap_m)
    by_label = {s.hypothesis.label: s for s in scored}
    msgs = []
    for h in hyps:
        s = by_label.get(h.label)
        if s is None:
            msgs.append(GraspHypothesisOut(h.X_GO, 0.0, h.label, "pruned by the grasp checks"))
        else:
            msgs.append(GraspHypothesisOut(h.X_GO, s.score, h.label))
    best = scored[0]
    chosen = [h.label for h in hyps].index(best.hypothesis.label)
    X_GO = best.hypothesis.X_GO
    steps = []
    if grasp_type is GraspType.INNER and bore_sides is not None and jaw_gap_m is not None:
        X_GS_ = np.asarray(X_GS, float)
        c_G = X_GS_[:3, :3] @ (phi_obj_S[1:4] / phi_obj_S[0]) + X_GS_[:3, 3]
        # the bore the hypothesis puts on the TCP axis
        bore = min(part.bores, key=lambda b: float(np.linalg.norm((X_GO[:3, :3] @ b.p_O + X_GO[:3, 3])[:2])))
        X_GO, _, decided = grasp_pose_from_com_and_gap(c_G, X_GO, part.p_OC, bore.p_O, 0.5 * bore.diameter_m, bore_sides,
                                                       gripper.jaw_thickness_m, gripper.jaw_width_m, float(jaw_gap_m))
        if not decided:
            raise NoFeasibleHypothesisError("the principal axes do not yet tell on which side of the TCP axis the bore sits")
        steps.append("com+gap")
    elif grasp_type is GraspType.INNER and degenerate_rel_gap > 0.0:
        X_GO = level_about_long_axis(X_GO, part)
        steps.append("level")
    if grasp_type is GraspType.INNER and cov_obj is not None and not steps[-1:] == ["com+gap"]:
        X_GO = fit_inner_grasp(phi_obj_S, cov_obj, part, inv_X(X_GS), X_GO)
        steps.append("fit")
    if steps:
        # the published grasp pose is the refined one: a hypothesis of its own, the chosen one
        msgs[chosen] = GraspHypothesisOut(msgs[chosen].X_GO, msgs[chosen].score, msgs[chosen].label, "refined: " + ", ".join(steps))
        msgs.append(GraspHypothesisOut(X_GO, best.score, best.hypothesis.label + "+" + "+".join(steps)))
        chosen = len(msgs) - 1
    return GraspPoseChoice(X_GO, scored, GraspPoseOut(msgs, chosen, float(skld), True))


def level_about_long_axis(X_GO: np.ndarray, part: PartDescription) -> np.ndarray:
    """Turn the hypothesis about the part's distinct principal axis (through the COM) so its bore
    axis z_O comes as close to +-z_G as that axis allows: the inner grasp's constraint, for the roll
    the nearly equal moments leave open (the COM and the distinct axis stay)."""
    a_O = part.R_OP[:, 0]  # the distinct (smallest-moment) axis in O
    R = X_GO[:3, :3]
    a_G = R @ a_O
    z_target = np.array([0.0, 0.0, 1.0 if R[2, 2] >= 0.0 else -1.0])
    z_new = z_target - (z_target @ a_G) * a_G
    n = float(np.linalg.norm(z_new))
    if n < 1e-6:
        return X_GO
    z_new /= n
    z_old = R[:, 2] - (R[:, 2] @ a_G) * a_G
    z_old /= np.linalg.norm(z_old)
    # rotation about a_G taking z_old to z_new
    angle = float(np.arctan2(np.cross(z_old, z_new) @ a_G, z_old @ z_new))
    K = np.array([[0.0, -a_G[2], a_G[1]], [a_G[2], 0.0, -a_G[0]], [-a_G[1], a_G[0], 0.0]])
    R_turn = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K
    p_GC = R @ part.p_OC + X_GO[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R_turn @ R
    out[:3, 3] = p_GC - out[:3, :3] @ part.p_OC
    return out


def place_pose(X_WF: np.ndarray, X_GO: np.ndarray, part: PartDescription) -> np.ndarray:
    """X_WG that seats the part at X_WF: X_WF S inv(X_GO), with S the part symmetry (or E) that keeps
    the approach axis z_G pointing most nearly down."""
    best, best_down = None, -np.inf
    p_OC = part.p_OC
    for R_sym in (np.eye(3),) + tuple(part.symmetry_rotations_O):
        # R_sym rotates about the COM in O axes: X = Trans(c) R Trans(-c).
        S = np.eye(4)
        S[:3, :3] = R_sym
        S[:3, 3] = p_OC - R_sym @ p_OC
        X_WG = X_WF @ S @ inv_X(X_GO)
        down = -X_WG[2, 2]
        if down > best_down:
            best, best_down = X_WG, down
    return best
