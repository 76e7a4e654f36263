"""What the controller sends in one cycle."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CycleEventOut:
    phase: str
    edge: str          # "start", "end" or "instant"
    detail: str = ""
    dead_time_s: float = 0.0


@dataclass
class VisionRequestOut:
    grasp_type: str                      # "outer" or "inner"
    stamp_ns: int                        # sim time of the request; the reply carries it back
    exclude_p_W: list[np.ndarray] = field(default_factory=list)
    exclude_radius_m: float = 0.0
    min_frame_stamp_ns: int | None = None  # frames taken at or after this (None: from the request on)

    @property
    def frames_from_ns(self) -> int:
        return self.stamp_ns if self.min_frame_stamp_ns is None else self.min_frame_stamp_ns


@dataclass
class InertialEstimateOut:
    """The online estimate of the grasped object's inertial parameters (paper Sec. III-A), in S."""

    phi: np.ndarray               # (10,) [m, m c, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]
    covariance: np.ndarray        # (10, 10)
    features: np.ndarray          # (4,) [m, I1, I2, I3]
    feature_covariance: np.ndarray
    skld: float
    samples: int
    estimation_step: int = 0
    phi_raw: np.ndarray | None = None   # (10,) the estimator's own, before the projection onto the
    projected: bool = False             # physically consistent set (phi is the projected one)


@dataclass
class GraspHypothesisOut:
    X_GO: np.ndarray
    score: float
    label: str
    reject_reason: str = ""


@dataclass
class GraspPoseOut:
    hypotheses: list[GraspHypothesisOut]
    chosen: int                   # index into hypotheses, -1 = none
    skld: float
    converged: bool


@dataclass
class ControlOutput:
    """The answer to one :class:`SensorFrame`: joint setpoints for the next step and side effects."""

    step: int
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray
    gripper: str | None = None           # "open", "close" or None (no change)
    events: list[CycleEventOut] = field(default_factory=list)
    vision_request: VisionRequestOut | None = None
    inertial: InertialEstimateOut | None = None   # published on estimation/inertial
    grasp_pose: GraspPoseOut | None = None        # published on estimation/grasp_pose
    place_pose_W: np.ndarray | None = None        # X_WG of the place pose, on estimation/place_pose
    finished: bool = False               # the run is over (bin empty, attempts used up)
    reset_fault: bool = False            # ask the drives to leave a fault with these setpoints (after a recovery)
