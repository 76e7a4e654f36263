"""A depth image as a foxglove.PointCloud in the camera's optical frame, decimated so a recording
stays small: every ``stride``-th pixel of every ``stride``-th row (stride 4: 1/16 of the pixels),
invalid pixels (depth 0) left out, x, y, z as float32 metres."""
from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

from binpick.geometry.camera import PinholeCamera
from binpick.viz.frames import CAMERA
from binpick.viz.messages import set_timestamp

_FIELDS = (("x", 0), ("y", 4), ("z", 8))
POINT_STRIDE_BYTES = 12


def decimated_points_C(depth_mm: np.ndarray, camera: PinholeCamera, stride: int = 4) -> np.ndarray:
    """(N, 3) float32 points in C (m) of every ``stride``-th valid pixel of a 16-bit depth image (mm)."""
    if stride < 1:
        raise ValueError(f"stride must be at least 1, got {stride}")
    if depth_mm.shape != camera.shape:
        raise ValueError(f"depth image {depth_mm.shape} does not match the camera's {camera.shape}")
    z_m = depth_mm[::stride, ::stride].astype(np.float32) * np.float32(1e-3)
    rays = camera.rays_C()[::stride, ::stride].astype(np.float32)
    valid = z_m > 0
    return (rays[valid] * z_m[valid][:, None]).astype(np.float32)


def point_cloud(points_C: np.ndarray, stamp_ns: int, frame_id: str = CAMERA) -> PointCloud:
    """A foxglove.PointCloud of (N, 3) points in ``frame_id`` (m)."""
    pts = np.ascontiguousarray(points_C, dtype="<f4")
    msg = PointCloud(frame_id=frame_id, point_stride=POINT_STRIDE_BYTES, data=pts.tobytes())
    set_timestamp(msg.timestamp, stamp_ns)
    msg.pose.orientation.w = 1.0
    for name, offset in _FIELDS:
        msg.fields.add(name=name, offset=offset, type=PackedElementField.FLOAT32)
    return msg


def points_of(msg: PointCloud) -> np.ndarray:
    """(N, 3) x, y, z of a point cloud written by :func:`point_cloud` (or any with float32 x, y, z)."""
    offsets = {f.name: f.offset for f in msg.fields if f.type == PackedElementField.FLOAT32}
    if not {"x", "y", "z"} <= offsets.keys() or msg.point_stride <= 0 or len(msg.data) % msg.point_stride:
        raise ValueError("a point cloud needs float32 x, y, z fields and data a whole number of points long")
    raw = np.frombuffer(msg.data, dtype=np.uint8).reshape(-1, msg.point_stride)
    return np.stack([raw[:, offsets[k]:offsets[k] + 4].copy().view("<f4")[:, 0] for k in "xyz"], axis=1)
