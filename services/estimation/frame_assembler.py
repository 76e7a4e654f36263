"""Collects one emulator step's samples (JR3, ADIS, joint state, gripper state) into a SensorFrame.

The samples travel on their own keys; a frame is complete when all four of one step are in.
Older incomplete steps are dropped and counted (a late or lost sample), never waited for. A
sample of a step already answered is late, unless its stream started over (a new sender, or a
step far behind: a restarted emulator counts from 0 again): then the assembler starts afresh.
"""
from __future__ import annotations

import numpy as np

from binpick.msgs.convert import vec3
from binpick.msgs.v1 import robot_pb2, sensors_pb2
from services.estimation.sensor_frame import SensorFrame

_PARTS = ("wrench", "imu", "joints", "gripper")


# A step this far behind the last one answered is no late sample (samples of one sender arrive in
# order, and the controller's channels keep 256): the sender's steps start over.
RESTART_STEPS_BACK = 50


class FrameAssembler:
    def __init__(self) -> None:
        self._pending: dict[int, dict] = {}
        self.dropped_incomplete = 0
        self.last_step = -1
        self.restarts = 0

    def add(self, msg, new_stream: bool = False) -> SensorFrame | None:
        """The frame ``msg`` completes, if any; ``new_stream``: the sample is a new sender's first."""
        step = int(msg.header.step)
        if step <= self.last_step:
            if new_stream or step + RESTART_STEPS_BACK < self.last_step:
                self._pending.clear()
                self.last_step = -1
                self.restarts += 1
            else:
                self.dropped_incomplete += 1  # a sample for a step already answered
                return None
        slot = self._pending.setdefault(step, {"stamp_ns": int(msg.header.stamp_ns)})
        if isinstance(msg, sensors_pb2.Wrench):
            slot["wrench"] = msg
        elif isinstance(msg, sensors_pb2.Imu):
            slot["imu"] = msg
        elif isinstance(msg, sensors_pb2.JointState):
            slot["joints"] = msg
        elif isinstance(msg, robot_pb2.GripperState):
            slot["gripper"] = msg
        else:
            return None
        if not all(p in slot for p in _PARTS):
            return None
        for old in [s for s in self._pending if s < step]:
            del self._pending[old]
            self.dropped_incomplete += 1
        del self._pending[step]
        self.last_step = step
        w, i, j, g = slot["wrench"], slot["imu"], slot["joints"], slot["gripper"]
        return SensorFrame(
            step=step,
            stamp_ns=slot["stamp_ns"],
            q_rad=np.array(j.position_rad),
            qd_rad_s=np.array(j.velocity_radps),
            force_S_n=vec3(w.force_n),
            torque_S_nm=vec3(w.torque_nm),
            a_S_jr3_mps2=vec3(w.linear_acceleration_mps2),
            alpha_S_jr3_radps2=vec3(w.angular_acceleration_radps2),
            w_I_radps=vec3(i.angular_velocity_radps),
            a_I_mps2=vec3(i.linear_acceleration_mps2),
            gripper_width_m=g.width_m,
            gripper_closed=g.phase == robot_pb2.GripperState.CLOSED,
            gripper_open=g.phase == robot_pb2.GripperState.OPEN,
        )
