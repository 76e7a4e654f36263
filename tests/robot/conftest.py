"""Shared fixtures for the arm tests: an independent pinocchio model of the same arm."""

import numpy as np
import pinocchio as pin
import pytest

from binpick.robot import RX60


def random_pose_on_flange(rng: np.random.Generator, scale_m: float = 0.15) -> np.ndarray:
    """A random tool frame X_FT (4x4) near the flange."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    X = np.eye(4)
    X[:3, :3] = pin.Quaternion(q[0], q[1], q[2], q[3]).toRotationMatrix()
    X[:3, 3] = rng.uniform(-scale_m, scale_m, 3)
    return X


def build_pinocchio_model(params=RX60, X_FT=None):
    """Pinocchio model from the zero-pose geometry: joint i placed at the difference of listed joint
    positions, revolute about its listed axis (RZ or RY), plus a tool frame on joint 6."""
    model = pin.Model()
    joint_models = {1: pin.JointModelRY, 2: pin.JointModelRZ}
    parent = 0
    prev = np.zeros(3)
    for i in range(6):
        p = np.array(params.joint_positions_at_zero_m[i])
        axis = np.array(params.joint_axes_at_zero[i])
        k = int(np.argmax(axis))
        parent = model.addJoint(
            parent, joint_models[k](), pin.SE3(np.eye(3), p - prev), f"j{i + 1}"
        )
        prev = p
    X = np.eye(4) if X_FT is None else X_FT
    fid = model.addFrame(
        pin.Frame("tool", parent, 0, pin.SE3(X[:3, :3], X[:3, 3]), pin.FrameType.OP_FRAME)
    )
    return model, fid


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(600)
