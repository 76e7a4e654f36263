"""Vision results as messages: binpick.v1.GripperPoseResult, foxglove PoseInFrame and debug images."""
from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from binpick.msgs.convert import pose_in_frame, set_pose
from binpick.msgs.v1 import vision_pb2
from services.vision.algorithm.result import PoseStatus
from services.vision.engine import PoseReply

_STATUS = {
    PoseStatus.POSE: vision_pb2.GripperPoseResult.POSE,
    PoseStatus.NO_VALID_POSE: vision_pb2.GripperPoseResult.NO_VALID_POSE,
    PoseStatus.BIN_EMPTY: vision_pb2.GripperPoseResult.BIN_EMPTY,
    PoseStatus.INVALID_FRAME: vision_pb2.GripperPoseResult.INVALID_FRAME,
}
_CORRELATION_MS = ("average", "calibration", "preprocess", "correlation", "maxima")


def result_msg(reply: PoseReply, include_timings: bool = True) -> vision_pb2.GripperPoseResult:
    res = reply.result
    msg = vision_pb2.GripperPoseResult(status=_STATUS[res.status], reason=res.reason,
                                       grasp_type=vision_pb2.INNER if reply.request.grasp.value == "inner" else vision_pb2.OUTER,
                                       request_stamp_ns=reply.request.stamp_ns)
    newest = reply.frames[-1] if reply.frames else None
    msg.header.stamp_ns = newest.stamp_ns if newest else reply.request.stamp_ns
    msg.header.frame_id = "world"
    msg.frame_seqs.extend(f.seq for f in reply.frames)
    msg.frame_stamps_ns.extend(f.stamp_ns for f in reply.frames)
    if res.pose is not None:
        set_pose(msg.X_WG, res.pose.X_WG)
        msg.phi_rad = res.pose.phi_rad
        msg.approach_depth_m = res.pose.d_a_m
        msg.to_support = res.pose.to_support
    for h in res.hypotheses:
        hyp = msg.hypotheses.add(u_px=h.pixel[0], v_px=h.pixel[1], score=h.score_m,
                                 phi_rad=0.0 if np.isnan(h.phi_rad) else h.phi_rad,
                                 approach_depth_m=0.0 if np.isnan(h.d_a_m) else h.d_a_m, reject_reason=h.reason)
        if not h.reason and h.pose is not None:
            set_pose(hyp.X_WG, h.pose.X_WG)
            hyp.to_support = h.pose.to_support
        if h.p_W is not None:
            hyp.p_w.x, hyp.p_w.y, hyp.p_w.z = (float(x) for x in h.p_W)
    if res.features is not None:
        msg.region_direction_rad = res.features.angle_rad
        msg.region_extent_major_m = res.features.length_m
        msg.region_extent_minor_m = res.features.width_m
    if include_timings:
        t = res.timings_s
        corr = sum(t.get(k, 0.0) for k in _CORRELATION_MS)
        msg.timings.correlation_ms = corr * 1e3
        msg.timings.evaluation_ms = t.get("evaluation", 0.0) * 1e3
        msg.timings.total_ms = t.get("total", 0.0) * 1e3
    return msg


def gripper_pose_msg(reply: PoseReply):
    stamp = reply.frames[-1].stamp_ns if reply.frames else reply.request.stamp_ns
    return pose_in_frame(reply.result.pose.X_WG, "world", stamp)


def correlation_image(reply: PoseReply) -> RawImage | None:
    """The correlation map C as a 32-bit float image (metres of height contrast), for Foxglove."""
    C = reply.result.correlation
    if C is None:
        return None
    C = np.ascontiguousarray(C, dtype=np.float32)
    msg = RawImage(frame_id="kinect_depth_optical", width=C.shape[1], height=C.shape[0], encoding="32FC1", step=4 * C.shape[1], data=C.tobytes())
    stamp = reply.frames[-1].stamp_ns if reply.frames else reply.request.stamp_ns
    msg.timestamp.seconds, msg.timestamp.nanos = divmod(int(stamp), 1_000_000_000)
    return msg
