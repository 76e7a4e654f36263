"""What vision shows a person, apart from Algorithm 1: the depth it receives as a decimated point
cloud in the camera frame (``vision/debug/points``, at most 5 Hz sim time), and each reply's
hypotheses as footprints with the reason a hypothesis was rejected (``vision/debug/footprints``).
Built from the nominal cell (config/cell.json) and the frames vision was given."""
from __future__ import annotations

import numpy as np

from binpick import keys
from binpick.cell.cell import CellDescription
from binpick.cell.gripper import GripperGeometry
from binpick.geometry.transforms import apply_X
from binpick.service import ServiceFrame
from binpick.viz.cloud import decimated_points_C, point_cloud
from binpick.viz.footprints import HypothesisView, footprints
from services.vision.engine import DepthSample, PoseReply

POINTS_MIN_PERIOD_NS = 200_000_000  # 5 Hz sim time at most
POINTS_STRIDE = 4                   # every 4th pixel of every 4th row: 160 x 120 of 640 x 480


def hypothesis_views(reply: PoseReply, cell: CellDescription) -> list[HypothesisView]:
    """The reply's hypotheses where they were found: at their gripper pose, or (rejected before a
    pose was made) where the newest frame's depth puts their pixel."""
    depth_mm = reply.frames[-1].depth_mm if reply.frames else None
    chosen = reply.result.pose
    views = []
    for i, h in enumerate(reply.result.hypotheses):
        X_WG = h.pose.X_WG if h.pose is not None else None
        if X_WG is not None:
            p_W = X_WG[:3, 3].copy()
        else:
            u, v = (int(round(c)) for c in h.pixel)
            z_mm = float(depth_mm[v, u]) if depth_mm is not None and 0 <= v < depth_mm.shape[0] and 0 <= u < depth_mm.shape[1] else 0.0
            if z_mm <= 0.0:
                continue  # no depth there to place it at: it stays in vision/result
            p_W = apply_X(cell.X_WC, cell.camera.unproject(np.array(h.pixel, float), z_mm * 1e-3))
        views.append(HypothesisView(i, X_WG, p_W, h.reason, float(h.score_m),
                                    float(h.d_a_m) if np.isfinite(h.d_a_m) else 0.0, tuple(h.pixel),
                                    chosen=chosen is not None and h.pose is chosen))
    return views


class VisionViewPublisher:
    def __init__(self, frame: ServiceFrame, cell: CellDescription, gripper: GripperGeometry):
        self.cell = cell
        self.gripper = gripper
        self.pub_points = frame.publisher(keys.VISION_POINTS)
        self.pub_footprints = frame.publisher(keys.VISION_FOOTPRINTS)
        self._points_stamp_ns: int | None = None

    def on_frame(self, sample: DepthSample) -> None:
        if self._points_stamp_ns is not None and sample.stamp_ns - self._points_stamp_ns < POINTS_MIN_PERIOD_NS:
            return
        self._points_stamp_ns = sample.stamp_ns
        points_C = decimated_points_C(sample.depth_mm, self.cell.camera, POINTS_STRIDE)
        self.pub_points.put(point_cloud(points_C, sample.stamp_ns))

    def on_reply(self, reply: PoseReply) -> None:
        stamp = reply.frames[-1].stamp_ns if reply.frames else reply.request.stamp_ns
        self.pub_footprints.put(footprints(hypothesis_views(reply, self.cell), self.gripper, stamp, reply.result.status.value))
