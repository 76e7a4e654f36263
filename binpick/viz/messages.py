"""Foxglove message helpers shared by the scene, the frames and the point cloud: poses, colours,
stamps, and the FrameTransforms of a frame tree."""
from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms

from binpick.msgs.convert import quat_from_R
from binpick.cell.cell import CellDescription
from binpick.robot.parameters import N_JOINTS, ArmParameters
from binpick.viz.frames import GRIPPER, PART, FrameEdge, joint_quaternion, link_edges, static_edges


def set_timestamp(msg, stamp_ns: int) -> None:
    """A google.protobuf.Timestamp field from sim-time nanoseconds."""
    msg.seconds, msg.nanos = divmod(int(stamp_ns), 1_000_000_000)


def set_fox_pose(msg, X: np.ndarray) -> None:
    """A foxglove.Pose from a 4x4 pose (m)."""
    msg.position.x, msg.position.y, msg.position.z = (float(a) for a in X[:3, 3])
    msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z = quat_from_R(X[:3, :3])


def set_color(msg, rgba: tuple[float, float, float, float]) -> None:
    msg.r, msg.g, msg.b, msg.a = rgba


def frame_transforms(edges: list[FrameEdge], stamp_ns: int) -> FrameTransforms:
    """One foxglove.FrameTransforms holding every edge of a frame tree, all stamped ``stamp_ns``."""
    msg = FrameTransforms()
    for e in edges:
        t = msg.transforms.add(parent_frame_id=e.parent, child_frame_id=e.child)
        set_timestamp(t.timestamp, stamp_ns)
        t.translation.x, t.translation.y, t.translation.z = (float(a) for a in e.X_PC[:3, 3])
        t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z = quat_from_R(e.X_PC[:3, :3])
    return msg


class FrameTransformsWriter:
    """Refills one FrameTransforms of the cell's tree, cheaply enough for the 2 ms loop: the static
    edges are written once, a link's rotation is a half-angle quaternion of its joint angle (its
    offset from the link before never changes), the held part's edge is converted only when the
    estimate changes."""

    def __init__(self, cell: CellDescription, params: ArmParameters):
        edges = static_edges(cell) + link_edges(np.zeros(N_JOINTS), params)
        self._fixed = frame_transforms(edges, 0)
        self._links = [self._fixed.transforms[len(edges) - N_JOINTS + i] for i in range(N_JOINTS)]
        self._axes = params.axis_index
        self._part = frame_transforms([FrameEdge(GRIPPER, PART, np.eye(4))], 0)
        self._part_X_GO: np.ndarray | None = None

    def fill(self, q_link_rad, X_GO: np.ndarray | None, stamp_ns: int) -> FrameTransforms:
        """The tree at link angles q_link_rad (rad), with the part's edge when X_GO (its pose in G) is
        given; the returned message is reused by the next call."""
        s, n = divmod(int(stamp_ns), 1_000_000_000)
        for t, axis, q in zip(self._links, self._axes, q_link_rad.tolist() if hasattr(q_link_rad, "tolist") else q_link_rad):
            t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z = joint_quaternion(axis, q)
        for t in self._fixed.transforms:
            t.timestamp.seconds, t.timestamp.nanos = s, n
        if X_GO is None:
            return self._fixed
        if X_GO is not self._part_X_GO:
            self._part_X_GO = X_GO
            self._part = frame_transforms([FrameEdge(GRIPPER, PART, X_GO)], 0)
        msg = FrameTransforms()
        msg.CopyFrom(self._fixed)
        part = msg.transforms.add()
        part.CopyFrom(self._part.transforms[0])
        part.timestamp.seconds, part.timestamp.nanos = s, n
        return msg
