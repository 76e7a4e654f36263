"""Gripper pose estimation from depth images (the paper's Section II, Algorithm 1): pure functions
on arrays, no transport. Entry points: GripperPoseEstimator(cell, gripper, params).compute(frames)
and compute_gripper_pose(frames, cell, gripper, params)."""

from services.vision.algorithm.calibration import DepthCorrection, estimate_depth_correction
from services.vision.algorithm.cell_model import BinGeometry, CellModel
from services.vision.algorithm.kernel import GraspType, build_kernel
from services.vision.algorithm.overlay import footprint_polygons_px, footprint_polygons_W
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator, compute_gripper_pose
from services.vision.algorithm.result import GripperPose, Hypothesis, PoseStatus, RegionFeatures, VisionResult

__all__ = [
    "BinGeometry",
    "CellModel",
    "DepthCorrection",
    "GraspType",
    "GripperPose",
    "GripperPoseEstimator",
    "Hypothesis",
    "PoseStatus",
    "RegionFeatures",
    "VisionParams",
    "VisionResult",
    "build_kernel",
    "compute_gripper_pose",
    "estimate_depth_correction",
    "footprint_polygons_W",
    "footprint_polygons_px",
]
