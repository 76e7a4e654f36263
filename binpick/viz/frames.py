"""The cell's frame tree from joint angles: world, robot base, links, flange, wrist sensor, IMU,
gripper, camera and the held part's estimated frame.

Frame names put the monogram letter the code uses after a readable name (``gripper_G`` is G of
``X_WG``); ``world`` is W and ``kinect_depth_optical`` the camera's optical frame C, the frame id
the depth images already carry. Each edge is the pose of the child in its parent, so a Foxglove
3D panel (or any tf reader) composes the tree itself.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.geometry.transforms import inv_X
from binpick.robot.forward import link_frames
from binpick.robot.parameters import N_JOINTS, ArmParameters

WORLD = "world"
BASE = "base_B"
LINKS = tuple(f"link{i}_L{i}" for i in range(1, N_JOINTS + 1))
FLANGE = "flange_F"
JR3 = "jr3_S"
IMU = "adis_I"
GRIPPER = "gripper_G"
CAMERA = "kinect_depth_optical"
PART = "part_O"
ARM_FRAMES = (BASE, *LINKS, FLANGE, JR3, IMU, GRIPPER)


@dataclass(frozen=True)
class FrameEdge:
    """The pose X_PC (4x4, m) of frame ``child`` C in frame ``parent`` P."""

    parent: str
    child: str
    X_PC: np.ndarray


def static_edges(cell: CellDescription) -> list[FrameEdge]:
    """The edges that never move: base and camera in the world, the wrist frames on the flange."""
    return [
        FrameEdge(WORLD, BASE, cell.X_WB),
        FrameEdge(WORLD, CAMERA, cell.X_WC),
        FrameEdge(LINKS[-1], FLANGE, np.eye(4)),  # F = L6 (binpick.robot.parameters)
        FrameEdge(FLANGE, JR3, cell.X_FS),
        FrameEdge(JR3, IMU, cell.X_SI),
        FrameEdge(JR3, GRIPPER, cell.X_SG),
    ]


def link_edges(q_link_rad: np.ndarray, params: ArmParameters) -> list[FrameEdge]:
    """Each link's pose in the one before it (link 1 in the base) for link angles q_link_rad (rad)."""
    X_BL = link_frames(np.asarray(q_link_rad, dtype=float), params)
    edges = [FrameEdge(BASE, LINKS[0], X_BL[0])]
    for i in range(1, N_JOINTS):
        edges.append(FrameEdge(LINKS[i - 1], LINKS[i], inv_X(X_BL[i - 1]) @ X_BL[i]))
    return edges


def joint_quaternion(axis_index: int, q_rad: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of link i in link i-1: a turn by q_rad about one axis (binpick.robot.parameters:
    the link frames are parallel at q = 0), so a half-angle quaternion, no matrix."""
    h = 0.5 * q_rad
    v = [0.0, 0.0, 0.0]
    v[axis_index] = math.sin(h)
    return (math.cos(h), v[0], v[1], v[2])


def cell_edges(cell: CellDescription, params: ArmParameters, q_link_rad: np.ndarray,
               X_GO: np.ndarray | None = None) -> list[FrameEdge]:
    """The whole tree at link angles q_link_rad; with the held part's estimated pose X_GO (in the
    gripper frame) when a part is held."""
    edges = static_edges(cell) + link_edges(q_link_rad, params)
    if X_GO is not None:
        edges.append(FrameEdge(GRIPPER, PART, np.asarray(X_GO, dtype=float)))
    return edges


def world_poses(edges: list[FrameEdge]) -> dict[str, np.ndarray]:
    """X_W<frame> of every frame reachable from the world through ``edges`` (any order)."""
    X_W = {WORLD: np.eye(4)}
    pending = list(edges)
    while pending:
        rest = [e for e in pending if e.parent not in X_W]
        if len(rest) == len(pending):
            raise ValueError(f"frames not connected to {WORLD!r}: {sorted({e.child for e in rest})}")
        for e in pending:
            if e.parent in X_W:
                X_W[e.child] = X_W[e.parent] @ e.X_PC
        pending = rest
    return X_W
