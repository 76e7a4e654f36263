"""Prune and score the pose hypotheses: grasp geometry, CAD geometry and visual features combined.

Each hypothesis' likelihood is the product of its checks' likelihoods (grasp type and jaw geometry,
palm clearance, and, if a depth image was taken at grasp time, the agreement of the predicted and the
observed region features). Hypotheses with likelihood 0 are pruned; the survivors' scores are their
likelihoods normalised to sum to 1 (a posterior under a uniform prior over the hypotheses).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from binpick.cell.gripper import GripperGeometry
from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import apply_X

from .depth_region_features import RegionFeatures, predicted_region_features
from .errors import NoFeasibleHypothesisError
from .grasp_constraints import GraspTolerances, check_grasp
from .part_description import GraspType, PartDescription
from .pose_hypotheses import PoseHypothesis

__all__ = ["VisualEvidence", "ScoredHypothesis", "visual_likelihood", "score_hypotheses"]


@dataclass(frozen=True)
class VisualEvidence:
    """The region features observed at grasp time and what is needed to predict them.

    Attributes:
        observed: features from :func:`depth_region_features`.
        X_CG: 4x4 pose of the gripper frame in the camera frame at grasp time (m).
        camera, grasp_uv, window_px: as passed to :func:`depth_region_features` (to crop the
            prediction alike).
        sigma_angle_rad: standard deviation of the angle residual.
        sigma_extent_m: standard deviation of the span and extent residuals.
        sigma_offset_m: standard deviation of each centroid-offset component.
        hard_sigma: residuals beyond this many standard deviations prune.
    """

    observed: RegionFeatures
    X_CG: np.ndarray
    camera: PinholeCamera
    grasp_uv: tuple[float, float]
    window_px: int
    sigma_angle_rad: float = np.deg2rad(10.0)
    sigma_extent_m: float = 0.01
    sigma_offset_m: float = 0.01
    hard_sigma: float = 4.0


@dataclass(frozen=True)
class ScoredHypothesis:
    """A surviving hypothesis with its score.

    Attributes:
        hypothesis: the pose hypothesis.
        score: normalised score (the survivors' scores sum to 1).
        likelihood: product of the factors.
        factors: each check's likelihood by name ("grasp", "palm", "visual").
        reasons: each check's short explanation.
    """

    hypothesis: PoseHypothesis
    score: float
    likelihood: float
    factors: dict[str, float] = field(default_factory=dict)
    reasons: dict[str, str] = field(default_factory=dict)


def _angle_diff_mod_pi(a: float, b: float) -> float:
    d = np.mod(a - b + 0.5 * np.pi, np.pi) - 0.5 * np.pi
    return float(d)


def visual_likelihood(
    X_GO: np.ndarray, part: PartDescription, evidence: VisualEvidence
) -> tuple[float, str]:
    """Likelihood of the observed region features under hypothesis X_GO (0: contradicted)."""
    X_CO = np.asarray(evidence.X_CG, dtype=float) @ X_GO
    pred = predicted_region_features(
        apply_X(X_CO, part.sample_points_O),
        evidence.X_CG[:3, 3],
        evidence.camera,
        evidence.grasp_uv,
        evidence.window_px,
    )
    if pred is None:
        return 0.0, "the part would not be visible around the grasp point"
    obs = evidence.observed
    span = pred.major_span_m
    if np.cos(obs.angle_rad - pred.angle_rad) < 0.0:
        # The two axis directions wrapped at 0/pi: measure the prediction along the observed one.
        span = -span[::-1]
    r = np.array(
        [
            _angle_diff_mod_pi(obs.angle_rad, pred.angle_rad) / evidence.sigma_angle_rad,
            *((obs.major_span_m - span) / evidence.sigma_extent_m),
            (obs.extent_minor_m - pred.extent_minor_m) / evidence.sigma_extent_m,
            *((obs.centroid_offset_C - pred.centroid_offset_C) / evidence.sigma_offset_m),
        ]
    )
    reason = (
        f"angle residual {np.rad2deg(r[0] * evidence.sigma_angle_rad):.1f} deg, "
        f"span residual {np.abs(r[1:3]).max() * evidence.sigma_extent_m * 1e3:.1f} mm, "
        f"offset residual {np.linalg.norm(r[4:]) * evidence.sigma_offset_m * 1e3:.1f} mm"
    )
    if np.any(np.abs(r) > evidence.hard_sigma):
        return 0.0, reason
    return float(np.exp(-0.5 * r @ r)), reason


def score_hypotheses(
    hypotheses: list[PoseHypothesis],
    part: PartDescription,
    gripper: GripperGeometry,
    grasp_type: GraspType,
    tolerances: GraspTolerances = GraspTolerances(),
    visual: VisualEvidence | None = None,
    jaw_gap_m: float | None = None,
) -> list[ScoredHypothesis]:
    """Prune and score; survivors sorted by score, best first.

    Args:
        hypotheses: from :func:`pose_hypotheses`.
        part: CAD data.
        gripper: jaw geometry.
        grasp_type: inner or outer grasp.
        tolerances: geometric tolerances.
        visual: depth-image evidence at grasp time, if any.
        jaw_gap_m: measured jaw gap at the grasp (m), if the gripper reports one.

    Raises:
        NoFeasibleHypothesisError: if every hypothesis is pruned.
    """
    scored: list[tuple[PoseHypothesis, float, dict[str, float], dict[str, str]]] = []
    for h in hypotheses:
        checks = check_grasp(h.X_GO, part, gripper, grasp_type, tolerances, jaw_gap_m)
        factors = {k: c.likelihood for k, c in checks.items()}
        reasons = {k: c.reason for k, c in checks.items()}
        if visual is not None:
            factors["visual"], reasons["visual"] = visual_likelihood(h.X_GO, part, visual)
        lik = float(np.prod(list(factors.values())))
        if lik > 0.0:
            scored.append((h, lik, factors, reasons))
    if not scored:
        raise NoFeasibleHypothesisError(
            f"all {len(hypotheses)} pose hypotheses of {part.name!r} were pruned"
        )
    total = sum(s[1] for s in scored)
    out = [ScoredHypothesis(h, lik / total, lik, f, r) for h, lik, f, r in scored]
    out.sort(key=lambda s: -s.score)
    return out
