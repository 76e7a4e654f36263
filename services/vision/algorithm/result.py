"""What compute_gripper_pose returns (never raises on bad frames: the status says what happened)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from services.vision.algorithm.calibration import DepthCorrection


class PoseStatus(str, Enum):
    POSE = "pose"
    NO_VALID_POSE = "no valid pose"
    BIN_EMPTY = "bin empty"
    INVALID_FRAME = "invalid frame"


@dataclass(frozen=True)
class GripperPose:
    """A collision-free gripper pose: X_WG (z_G = approach, x_G = closing direction) and d_a.

    The origin of G is on the grasped surface (outer: the part's top; inner: the top of the hole's
    wall) on the gripper's axis; the jaw tips may descend d_a_m along z_G from there.
    """

    X_WG: np.ndarray
    x_m: float
    y_m: float
    z_m: float
    phi_rad: float  # rotation of x_G about z_W, wrapped to the jaws' symmetry period
    d_a_m: float
    pixel: tuple[float, float]  # (u, v) full resolution
    depth_m: float  # corrected depth of the grasped surface
    grasp: str
    contact_level_m: float = 0.0  # outer grasps: depth below the top where the jaws first touch the part
    to_support: bool = False  # the jaws go down until they touch the bin floor beside a thin part
    tilt_deg: float = 0.0  # the approach's angle from the vertical (0: the paper's, along the optical axis)

    @property
    def overlap_m(self) -> float:
        """How far the jaw tips may reach below the contact level (m); the grasp-quality measure."""
        return self.d_a_m - self.contact_level_m


@dataclass(frozen=True)
class Hypothesis:
    """One evaluated hypothesis; reason == "" for a valid one, which then carries its pose."""

    pixel: tuple[float, float]
    score_m: float  # sign * C: height contrast of the kernel (m)
    phi_rad: float  # NaN when no orientation was found
    d_a_m: float  # NaN when not computed
    reason: str
    pose: "GripperPose | None" = field(default=None, compare=False)
    # the surface point under the correlation maximum in W (m): where a rejected hypothesis lies,
    # for a controller that rearranges the pile when no pose passes
    p_W: "np.ndarray | None" = field(default=None, compare=False)

    @property
    def valid(self) -> bool:
        return self.reason == ""


@dataclass(frozen=True)
class RegionFeatures:
    """Principal direction and extent of the region around the grasp, in W (for ambiguity pruning)."""

    angle_rad: float  # direction of the major axis about z_W, in [-pi/2, pi/2)
    length_m: float  # extent along the major axis
    width_m: float  # extent along the minor axis
    centroid_W: np.ndarray
    n_pixels: int
    clipped: bool  # the region reaches the border of the analysed window (true extent larger)


@dataclass
class VisionResult:
    status: PoseStatus
    reason: str = ""
    pose: GripperPose | None = None
    hypotheses: list[Hypothesis] = field(default_factory=list)
    features: RegionFeatures | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    correlation: np.ndarray | None = None  # C at search resolution (m)
    search_factor: int = 1
    closest_depth_m: float = float("nan")  # M_d
    pixel_scale_m: float = float("nan")  # s at M_d (m / full-resolution pixel)
    correction: DepthCorrection | None = None
    n_candidates: int = 0
    extrinsics: object | None = None  # the marker_pose.CameraPoseFit the pose was computed with (None: the told X_WC)
