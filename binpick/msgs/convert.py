"""Conversions between numpy poses/vectors and message fields (binpick.v1 and Foxglove types)."""
from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from binpick.msgs.v1 import common_pb2


def quat_from_R(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0 (Shepperd's method)."""
    m = np.asarray(R, float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    q = np.array(q)
    q /= np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    return tuple(float(x) for x in q)


def R_from_quat(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = np.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0:
        return np.eye(3)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def set_vec3(msg, v: np.ndarray) -> None:
    msg.x, msg.y, msg.z = (float(a) for a in v)


def vec3(msg) -> np.ndarray:
    return np.array([msg.x, msg.y, msg.z])


def set_pose(msg: common_pb2.Pose, X: np.ndarray) -> None:
    """Fill a binpick.v1.Pose from a 4x4 pose."""
    set_vec3(msg.position_m, X[:3, 3])
    msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z = quat_from_R(X[:3, :3])


def pose_X(msg: common_pb2.Pose) -> np.ndarray:
    X = np.eye(4)
    o = msg.orientation
    X[:3, :3] = R_from_quat(o.w, o.x, o.y, o.z)
    X[:3, 3] = vec3(msg.position_m)
    return X


def pose_in_frame(X: np.ndarray, frame_id: str, stamp_ns: int) -> PoseInFrame:
    """A foxglove.PoseInFrame of a 4x4 pose."""
    msg = PoseInFrame(frame_id=frame_id)
    msg.timestamp.seconds, msg.timestamp.nanos = divmod(int(stamp_ns), 1_000_000_000)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(a) for a in X[:3, 3])
    w, x, y, z = quat_from_R(X[:3, :3])
    msg.pose.orientation.w, msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z = w, x, y, z
    return msg


def pose_in_frame_X(msg: PoseInFrame) -> np.ndarray:
    X = np.eye(4)
    o = msg.pose.orientation
    X[:3, :3] = R_from_quat(o.w, o.x, o.y, o.z)
    X[:3, 3] = [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z]
    return X


def depth_mm(img) -> np.ndarray:
    """The pixels of a 16UC1 RawImage (millimetres, 0 = no reading) as a (height, width) uint16
    array, a view of its data: each row ``step`` bytes, of which the first ``width`` pixels count."""
    return np.frombuffer(img.data, dtype="<u2").reshape(img.height, img.step // 2)[:, : img.width]
