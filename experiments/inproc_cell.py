"""The cell in one process: emulator, vision engine and controller stepped in lockstep by function
calls. The same algorithm code the services run, with the Zenoh transport replaced by calls, so a
long experiment (hundreds of attempts, twice) fits on a 2-core machine; the services themselves are
exercised end to end by ``binpick demo`` and the end-to-end tests."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from services.estimation.controller import Controller
from services.estimation.sensor_frame import SensorFrame
from services.estimation.service import vision_pose_from_msg
from services.estimation.setpoint import CycleEventOut
from services.vision.algorithm.kernel import GraspType
from services.vision.engine import DepthSample, PoseRequest, VisionEngine
from services.vision.messages import result_msg
from sim.commands import Command, GripperCommand, JointCommand
from sim.depth import DepthCamera, frame_step
from sim.emulator import CellEmulator
from sim.outputs import StepOutput


def sensor_frame_of(out: StepOutput) -> SensorFrame:
    """What the controller reads of one step: the sensor channels, never the truth."""
    return SensorFrame(
        step=out.step, stamp_ns=out.stamp_ns, q_rad=out.robot.position_rad, qd_rad_s=out.robot.velocity_radps,
        force_S_n=out.jr3_force_n, torque_S_nm=out.jr3_torque_nm, a_S_jr3_mps2=out.jr3_accel_mps2,
        alpha_S_jr3_radps2=out.jr3_angaccel_radps2, w_I_radps=out.imu_gyro_radps, a_I_mps2=out.imu_accel_mps2,
        gripper_width_m=out.gripper.width_m, gripper_closed=out.gripper.phase == "closed",
        gripper_open=out.gripper.phase == "open",
    )


@dataclass
class StepRecord:
    """What an evaluator keeps of one step (sim time, joint state, truth summary)."""

    stamp_ns: int
    q_rad: np.ndarray
    qd_rad_s: np.ndarray


@dataclass
class RunLog:
    events: list[tuple[int, CycleEventOut]] = field(default_factory=list)
    vision_ms: list[float] = field(default_factory=list)
    vision_correlation_ms: list[float] = field(default_factory=list)
    vision_evaluation_ms: list[float] = field(default_factory=list)
    joint_stamps_ns: list[int] = field(default_factory=list)
    joint_velocity: list[np.ndarray] = field(default_factory=list)
    commands_refused: int = 0
    commands_held: int = 0
    steps: int = 0
    finish_reason: str = ""


class InProcessCell:
    """Steps the three parts in lockstep. The emulator must be built with ``depth="off"``: frames are
    rendered here on the Kinect's 30 Hz schedule, but only while a pose request still needs frames
    (a frame nobody reads costs 30 ms of rendering and changes nothing)."""

    def __init__(self, emulator: CellEmulator, controller: Controller, engine: VisionEngine,
                 on_step: Callable[[StepOutput, list[CycleEventOut]], None] | None = None, drain_s: float = 0.6):
        self.emu = emulator
        self.ctl = controller
        self.engine = engine
        self.on_step = on_step
        self.drain_s = drain_s
        self.log = RunLog()
        self._frame_index = 0
        cfg = emulator.config
        self._rate_hz = cfg.depth_rate_hz
        self.camera = emulator.new_depth_camera()  # the Kinect as emulated (true intrinsics)

    def _depth(self, out: StepOutput) -> None:
        if out.step < frame_step(self._frame_index, self.emu.steps_per_s, self._rate_hz):
            return
        index = self._frame_index
        self._frame_index += 1
        if self.engine.pending:
            frame = self.camera.frame(self.emu.data, index, out.step, out.stamp_ns)
            self.engine.add_frame(DepthSample(index, frame.stamp_ns, frame.depth_mm))

    def run(self, max_sim_s: float) -> RunLog:
        out = self.emu.last_output
        log = self.log
        max_steps = int(round(max_sim_s / self.emu.cycle_s))
        for _ in range(max_steps):
            self._depth(out)
            for reply in self.engine.ready():
                msg = result_msg(reply)
                log.vision_ms.append(msg.timings.total_ms)
                log.vision_correlation_ms.append(msg.timings.correlation_ms)
                log.vision_evaluation_ms.append(msg.timings.evaluation_ms)
                self.ctl.deliver_vision(vision_pose_from_msg(msg))
            cmd = self.ctl.on_frame(sensor_frame_of(out))
            log.events.extend((out.stamp_ns, e) for e in cmd.events)
            log.joint_stamps_ns.append(out.stamp_ns)
            log.joint_velocity.append(out.robot.velocity_radps)
            if cmd.vision_request is not None:
                req = cmd.vision_request
                exclude = np.array(req.exclude_p_W) if req.exclude_p_W else None
                self.engine.submit(PoseRequest(req.stamp_ns, GraspType(req.grasp_type), self.ctl.config.vision_frames,
                                               req.frames_from_ns, exclude, req.exclude_radius_m))
            if self.on_step is not None:
                self.on_step(out, cmd.events)
            if cmd.finished:
                log.finish_reason = self.ctl.finish_reason
                self._drain(cmd)
                break
            gripper = None if cmd.gripper is None else GripperCommand(close=cmd.gripper == "close")
            # the drives leave a fault only for a command that asks to (in lockstep every one does)
            out = self.emu.step(Command(JointCommand(out.step, cmd.position_rad, cmd.velocity_rad_s, reset_fault=cmd.reset_fault), gripper))
            log.steps += 1
        else:
            log.finish_reason = f"sim time limit {max_sim_s:.0f} s reached"
        out = self.emu.last_output
        log.commands_refused = out.robot.commands_refused
        log.commands_held = out.robot.commands_held
        return log

    def _drain(self, cmd) -> None:
        """Hold the arm for ``drain_s`` so evaluators see where the last part came to rest."""
        out = self.emu.last_output
        for _ in range(int(round(self.drain_s / self.emu.cycle_s))):
            out = self.emu.step(Command(JointCommand(out.step, cmd.position_rad), None))
            if self.on_step is not None:
                self.on_step(out, [])

    def close(self) -> None:
        self.camera.close()
        self.emu.close()
