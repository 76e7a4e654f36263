"""Scene helpers: arm poses of the cell, a part held in the gripper, the hand-joint excitation.

Used by tests, benchmarks and scenarios; everything is deterministic.
"""

from __future__ import annotations

import math

import numpy as np

from binpick.geometry.transforms import inv_X
from sim.commands import Command, GripperCommand, JointCommand
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.parts.spec import PartSpec

# Out of the Kinect's view: turned away from the bin, gripper pointing down (rad).
Q_PARK_RAD = tuple(math.radians(a) for a in (150.0, 20.0, 90.0, 0.0, 70.0, 0.0))


def gripper_pose_at(q_rad: np.ndarray, config: EmulatorConfig = EmulatorConfig()) -> np.ndarray:
    """True X_WG of the emulated arm at rest at q_rad (structure sagging under gravity)."""
    from dataclasses import replace

    e = CellEmulator(replace(config, depth=False), q_init_rad=q_rad)
    X = e.last_output.truth.X_WG.copy()
    e.close()
    return X


def held_part_emulator(
    part: PartSpec,
    X_GO: np.ndarray,
    gap_m: float,
    inner: bool,
    config: EmulatorConfig = EmulatorConfig(),
    q_rad: np.ndarray | None = None,
    settle_s: float = 0.2,
) -> CellEmulator:
    """An emulator with ``part`` between (outer grasp) or around (inner grasp) the jaws, gripping.

    The jaws start at inner gap ``gap_m`` with full pressure towards the part (closing for an outer
    grasp, opening for an inner one), the part at X_WG @ X_GO; then the emulator runs ``settle_s``
    holding the arm still so the grasp settles.
    """
    from dataclasses import replace

    cfg = replace(config, depth=False)
    X_WG = gripper_pose_at(q_rad if q_rad is not None else _home(), cfg)
    e = CellEmulator(cfg, parts=(part.with_pose(X_WG @ X_GO),), q_init_rad=q_rad,
                     gripper_closed=not inner, initial_gap_m=gap_m)
    q = e.last_output.robot.setpoint_rad
    for _ in range(int(round(settle_s / e.cycle_s))):
        e.step(Command(JointCommand(e.step_index, q), GripperCommand(close=not inner)))
    return e


def _home() -> np.ndarray:
    from binpick.robot.parameters import RX60

    return np.array(RX60.q_home_rad)


def hand_excitation(q0: np.ndarray, t_s: float, amplitude_rad=(0.3, 0.3, 0.3),
                    freq_hz=(1.0, 1.2, 1.1)) -> tuple[np.ndarray, np.ndarray]:
    """Setpoint and velocity of sinusoids on joints 4-6 about q0: A (1 - cos(w t)) starts at rest."""
    q, qd = np.array(q0, dtype=float), np.zeros(6)
    for k in range(3):
        w = 2.0 * np.pi * freq_hz[k]
        q[3 + k] += amplitude_rad[k] * (1.0 - np.cos(w * t_s))
        qd[3 + k] = amplitude_rad[k] * w * np.sin(w * t_s)
    return q, qd


def excite(e: CellEmulator, seconds: float, **kw) -> list:
    """Run the hand excitation for ``seconds`` from the current setpoint; returns the outputs."""
    q0 = e.last_output.robot.setpoint_rad.copy()
    close = e.pneumatic.closed_commanded
    outs = []
    for n in range(int(round(seconds / e.cycle_s))):
        q, qd = hand_excitation(q0, (n + 1) * e.cycle_s, **kw)
        outs.append(e.step(Command(JointCommand(e.step_index, q, qd), GripperCommand(close))))
    return outs


def pose_change(X_a: np.ndarray, X_b: np.ndarray) -> tuple[float, float]:
    """Translation (m) and rotation angle (deg) between two poses of the same frame."""
    D = inv_X(X_a) @ X_b
    c = np.clip(0.5 * (np.trace(D[:3, :3]) - 1.0), -1.0, 1.0)
    return float(np.linalg.norm(X_b[:3, 3] - X_a[:3, 3])), float(np.degrees(np.arccos(c)))
