"""Inner grasps in a pile: a bore, not a gap between parts. The jaws open only against walls they
can reach at the grip depth (a part seen through a bore is no wall), and the hole must be closed
across the jaws too (a slot between two parts is open there: the jaws would open fully)."""
from dataclasses import replace

import numpy as np

from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box, Cylinder

from .helpers import kinect_frames, scene_depth

INNER = VisionParams(grasp=GraspType.INNER)


def _slot():
    """Two 20 mm bars side by side with a 40 mm gap between them: a hole along x only."""
    return [Box(0.0, -0.04, 0.0, 0.16, 0.04, 0.02), Box(0.0, 0.04, 0.0, 0.16, 0.04, 0.02)]


def test_a_slot_between_two_parts_gets_no_inner_grasp(cell_and_walls, gripper):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, _slot())
    for frames in ([depth], kinect_frames(cell, depth, seed=4)):
        res = GripperPoseEstimator(cell, gripper, INNER).compute(frames)
        assert res.pose is None, res.pose
        assert any(h.reason == "hole open across the jaws" for h in res.hypotheses), [h.reason for h in res.hypotheses]
    # the check is what refuses it: without it the jaws would open in the slot
    res = GripperPoseEstimator(cell, gripper, replace(INNER, inner_closed_hole=False)).compute([depth])
    assert res.status is PoseStatus.POSE and abs(res.pose.y_m) < 0.005


def test_a_part_seen_through_the_bore_is_no_wall(cell_and_walls, gripper):
    """A ring (46 mm bore, 20 mm high) on a 10 mm stand, and inside its bore a part whose top lies
    14 mm below the ring's (a rod seen through another's bore): the jaws, 12 mm down at the grip,
    pass over it and open against the ring."""
    cell, wall_h = cell_and_walls
    stand = Cylinder(0.03, 0.02, radius_m=0.036, height_m=0.01)
    ring = Cylinder(0.03, 0.02, radius_m=0.036, height_m=0.02, inner_radius_m=0.023, base_z_m=0.01)
    inside = Box(0.03 + 0.012, 0.02, 0.0, 0.014, 0.034, 0.006, base_z_m=0.01)  # off-centre, along one side of the bore
    depth, _ = scene_depth(cell, wall_h, [stand, ring, inside])
    res = GripperPoseEstimator(cell, gripper, INNER).compute([depth])
    assert res.status is PoseStatus.POSE, [h.reason for h in res.hypotheses]
    assert np.hypot(res.pose.x_m - 0.03, res.pose.y_m - 0.02) < 0.004
    assert abs(res.pose.z_m - 0.03) < 0.003
    assert res.pose.d_a_m > gripper.epsilon_p_m
    # every wall at any level (the paper's test): the part inside reads as the near wall of a hole
    # too narrow for the closed jaws, or pulls the centre off the bore's
    res_any = GripperPoseEstimator(cell, gripper, replace(INNER, inner_wall_level_max_m=float("inf"))).compute([depth])
    assert res_any.pose is None or np.hypot(res_any.pose.x_m - 0.03, res_any.pose.y_m - 0.02) > 0.004
