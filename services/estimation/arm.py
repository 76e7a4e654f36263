"""The arm as the controller sees it: RX60 kinematics plus the cell's base and wrist frames.

X_WG(q) = X_WB X_BF(q) X_FS X_SG. All poses 4x4, metres.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.geometry.transforms import inv_X
from binpick.robot.forward import forward_kinematics, link_frames
from binpick.robot.inverse import inverse_kinematics
from binpick.robot.parameters import RX60, ArmParameters


@dataclass
class ArmModel:
    cell: CellDescription
    params: ArmParameters = RX60
    X_FG: np.ndarray = field(init=False)
    X_GF: np.ndarray = field(init=False)
    X_BW: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.X_FG = self.cell.X_FS @ self.cell.X_SG
        self.X_GF = inv_X(self.X_FG)
        self.X_BW = inv_X(self.cell.X_WB)

    def X_WF(self, q_rad: np.ndarray) -> np.ndarray:
        return self.cell.X_WB @ forward_kinematics(q_rad, self.params)

    def X_WS(self, q_rad: np.ndarray) -> np.ndarray:
        return self.X_WF(q_rad) @ self.cell.X_FS

    def X_WG(self, q_rad: np.ndarray) -> np.ndarray:
        return self.X_WF(q_rad) @ self.X_FG

    def ik_gripper(self, X_WG: np.ndarray, q_seed_rad: np.ndarray) -> np.ndarray:
        """Joint angles that put the gripper frame at X_WG, closest to q_seed; raises
        UnreachablePose / JointLimitViolation with the reason."""
        return inverse_kinematics(self.X_BW @ X_WG @ self.X_GF, self.params, q_seed=q_seed_rad)

    def body_points_W(self, q_rad: np.ndarray, samples_per_link: int = 4) -> np.ndarray:
        """Points along the arm's links and on the gripper (N x 3, world), for visibility checks."""
        frames = [self.cell.X_WB @ X for X in link_frames(q_rad, self.params)]
        joints = np.array([X[:3, 3] for X in frames])
        t = np.linspace(0.0, 1.0, samples_per_link, endpoint=False)[:, None]
        pts = [joints[i] + t * (joints[i + 1] - joints[i]) for i in range(len(joints) - 1)]
        X_WG = frames[-1] @ self.X_FG
        g = self.cell.gripper.geometry
        half_x = 0.5 * max(g.palm_x_m, g.gap_max_m + 2 * g.jaw_thickness_m)
        half_y = 0.5 * g.palm_y_m
        corners_G = np.array([[sx * half_x, sy * half_y, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, -g.finger_length_m)])
        pts.append((corners_G @ X_WG[:3, :3].T) + X_WG[:3, 3])
        pts.append(joints[-1:])
        return np.vstack(pts)
