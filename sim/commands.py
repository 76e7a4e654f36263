"""Commands the emulator accepts and the drive checks that refuse a setpoint (never an exception).

A joint command carries setpoints for one 2 ms cycle and names the emulator step it answers (the
step index of the output it was computed from). The drive refuses a setpoint beyond a joint limit,
or a jump no drive could follow (velocity or acceleration beyond the arm's limits times a margin);
the robot then holds its last accepted setpoint and reports the fault until a command with
``reset_fault`` arrives.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class FaultCode(IntEnum):
    """Values as binpick.v1.RobotFault.Code."""

    NONE = 0
    JOINT_LIMIT = 1
    VELOCITY_JUMP = 2
    MALFORMED = 3


@dataclass(frozen=True)
class Fault:
    code: FaultCode = FaultCode.NONE
    message: str = ""
    step: int = 0


NO_FAULT = Fault()


@dataclass(frozen=True)
class JointCommand:
    """Setpoints of one cycle: positions (rad), optional velocity feed-forward (rad/s)."""

    step: int
    position_rad: np.ndarray
    velocity_radps: np.ndarray | None = None
    reset_fault: bool = False
    acceleration_radps2: np.ndarray | None = None  # feed-forward; real time extrapolates late commands with it


@dataclass(frozen=True)
class GripperCommand:
    close: bool


@dataclass(frozen=True)
class Command:
    """What arrives for one cycle: any of a joint command and a gripper command (None if absent)."""

    joints: JointCommand | None = None
    gripper: GripperCommand | None = None


def check_setpoint(
    q_new: np.ndarray,
    qd_new: np.ndarray | None,
    q_last: np.ndarray,
    v_last: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt_s: float,
    v_margin: float,
    a_margin: float,
    step: int,
) -> Fault:
    """NO_FAULT when a drive can follow q_new after q_last (its last setpoint, moving at v_last)."""
    q_new = np.asarray(q_new, dtype=float)
    if q_new.shape != (6,) or not np.all(np.isfinite(q_new)):
        return Fault(FaultCode.MALFORMED, f"position setpoint must be 6 finite numbers, got shape {q_new.shape}", step)
    if qd_new is not None:
        qd_new = np.asarray(qd_new, dtype=float)
        if qd_new.shape != (6,) or not np.all(np.isfinite(qd_new)):
            return Fault(FaultCode.MALFORMED, "velocity feed-forward must be 6 finite numbers", step)
    for j in range(6):
        if not lower[j] <= q_new[j] <= upper[j]:
            return Fault(
                FaultCode.JOINT_LIMIT,
                f"joint {j + 1} setpoint {q_new[j]:.4f} rad outside [{lower[j]:.4f}, {upper[j]:.4f}] rad",
                step,
            )
    v = (q_new - q_last) / dt_s
    for j in range(6):
        if abs(v[j]) > v_margin * v_max[j]:
            return Fault(
                FaultCode.VELOCITY_JUMP,
                f"joint {j + 1} jump {q_new[j] - q_last[j]:+.5f} rad in {dt_s * 1e3:.1f} ms "
                f"({v[j]:+.3f} rad/s, limit {v_max[j]:.3f} rad/s)",
                step,
            )
        if qd_new is not None and abs(qd_new[j]) > v_margin * v_max[j]:
            return Fault(FaultCode.VELOCITY_JUMP,
                         f"joint {j + 1} velocity feed-forward {qd_new[j]:+.3f} rad/s beyond {v_max[j]:.3f}", step)
    a = (v - v_last) / dt_s
    for j in range(6):
        if abs(a[j]) > a_margin * a_max[j]:
            return Fault(
                FaultCode.VELOCITY_JUMP,
                f"joint {j + 1} velocity step {v[j] - v_last[j]:+.4f} rad/s in one cycle "
                f"({a[j]:+.1f} rad/s^2, limit {a_max[j]:.1f} rad/s^2)",
                step,
            )
    return NO_FAULT
