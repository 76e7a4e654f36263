"""Every hypothesis, rejected ones too, says where its correlation maximum lies in the world: the
controller pushes the pile there when no pose passes. Known answer: the tops of the synthetic boxes."""
from __future__ import annotations

import numpy as np

from services.estimation.service import vision_pose_from_msg
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.engine import PoseReply, PoseRequest
from services.vision.algorithm.kernel import GraspType
from services.vision.messages import result_msg

from .helpers import scene_depth
from .test_region_split import LOW, TOP


def on_top_of(box, p_W: np.ndarray, tol_m: float = 0.003) -> bool:
    """``p_W`` lies on the top face of ``box`` (within ``tol_m``)."""
    c, s = np.cos(box.yaw_rad), np.sin(box.yaw_rad)
    d = np.array([[c, s], [-s, c]]) @ (p_W[:2] - [box.x_m, box.y_m])
    return (abs(d[0]) <= box.size_x_m / 2 + tol_m and abs(d[1]) <= box.size_y_m / 2 + tol_m
            and abs(p_W[2] - (box.base_z_m + box.height_m)) <= tol_m)


def test_rejected_hypotheses_carry_their_surface_point_through_the_message(cell_and_walls, gripper):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [TOP, LOW])
    res = GripperPoseEstimator(cell, gripper, VisionParams(split_region_depths_m=())).compute([depth])
    assert res.status is PoseStatus.NO_VALID_POSE and res.hypotheses
    best = max(res.hypotheses, key=lambda h: h.score_m)
    assert all(h.p_W is not None for h in res.hypotheses)
    # each maximum lies on the surface of one of the boxes, at its height
    for h in res.hypotheses:
        assert any(on_top_of(box, h.p_W) for box in (TOP, LOW)), h

    msg = result_msg(PoseReply(PoseRequest(0, GraspType.OUTER, 1, 0), res, []))
    reply = vision_pose_from_msg(msg)
    assert reply.status == "no valid pose"
    assert len(reply.hypotheses) == len(res.hypotheses)
    assert all(not h.valid and h.X_WG is None and h.reason for h in reply.hypotheses)
    got = max(reply.hypotheses, key=lambda h: h.score)
    assert np.allclose(got.p_W, best.p_W)
