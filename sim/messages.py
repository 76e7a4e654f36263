"""StepOutput <-> binpick.v1 / Foxglove messages (the only place the emulator meets protobuf)."""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from binpick.geometry.camera import PinholeCamera
from binpick.msgs.convert import set_pose, set_vec3
from binpick.msgs.v1 import robot_pb2, sensors_pb2, truth_pb2
from sim.commands import GripperCommand, JointCommand
from sim.outputs import DepthFrame, StepOutput

DEPTH_FRAME_ID = "kinect_depth_optical"
_PHASE = {"open": robot_pb2.GripperState.OPEN, "closed": robot_pb2.GripperState.CLOSED,
          "opening": robot_pb2.GripperState.OPENING, "closing": robot_pb2.GripperState.CLOSING}


def _header(msg, o: StepOutput, frame_id: str) -> None:
    msg.header.stamp_ns, msg.header.step, msg.header.frame_id = o.stamp_ns, o.step, frame_id


def wrench_msg(o: StepOutput) -> sensors_pb2.Wrench:
    m = sensors_pb2.Wrench()
    _header(m, o, "jr3_S")
    set_vec3(m.force_n, o.jr3_force_n)
    set_vec3(m.torque_nm, o.jr3_torque_nm)
    set_vec3(m.linear_acceleration_mps2, o.jr3_accel_mps2)
    set_vec3(m.angular_acceleration_radps2, o.jr3_angaccel_radps2)
    return m


def imu_msg(o: StepOutput) -> sensors_pb2.Imu:
    m = sensors_pb2.Imu()
    _header(m, o, "adis_I")
    set_vec3(m.angular_velocity_radps, o.imu_gyro_radps)
    set_vec3(m.linear_acceleration_mps2, o.imu_accel_mps2)
    return m


def joint_state_msg(o: StepOutput) -> sensors_pb2.JointState:
    m = sensors_pb2.JointState()
    _header(m, o, "joints")
    m.position_rad[:] = o.robot.position_rad.tolist()
    m.velocity_radps[:] = o.robot.velocity_radps.tolist()
    m.effort_nm[:] = o.robot.effort_nm.tolist()
    return m


def robot_state_msg(o: StepOutput) -> robot_pb2.RobotState:
    m = robot_pb2.RobotState()
    _header(m, o, "joints")
    m.joints.CopyFrom(joint_state_msg(o))
    m.fault.code = int(o.robot.fault.code)
    m.fault.message = o.robot.fault.message
    m.fault.step = o.robot.fault.step
    m.commands_received = o.robot.commands_received
    m.commands_held = o.robot.commands_held
    m.commands_refused = o.robot.commands_refused
    m.commanded_position_rad[:] = o.robot.setpoint_rad.tolist()
    m.holding = o.robot.holding
    m.last_command_age_steps = o.robot.last_command_age_steps
    return m


def gripper_state_msg(o: StepOutput) -> robot_pb2.GripperState:
    m = robot_pb2.GripperState(phase=_PHASE[o.gripper.phase], width_m=o.gripper.width_m)
    _header(m, o, "gripper_G")
    return m


def depth_msg(f: DepthFrame) -> RawImage:
    h, w = f.depth_mm.shape
    m = RawImage(frame_id=DEPTH_FRAME_ID, width=w, height=h, encoding="16UC1", step=2 * w,
                 data=np.ascontiguousarray(f.depth_mm, dtype="<u2").tobytes())
    m.timestamp.seconds, m.timestamp.nanos = divmod(int(f.stamp_ns), 1_000_000_000)
    return m


def camera_info_msg(cam: PinholeCamera, stamp_ns: int) -> CameraCalibration:
    K = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0]
    P = [cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    m = CameraCalibration(frame_id=DEPTH_FRAME_ID, width=cam.width, height=cam.height, distortion_model="plumb_bob",
                          D=[0.0] * 5, K=K, R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], P=P)
    m.timestamp.seconds, m.timestamp.nanos = divmod(int(stamp_ns), 1_000_000_000)
    return m


def truth_parts_msg(o: StepOutput) -> truth_pb2.PartPoses:
    m = truth_pb2.PartPoses()
    _header(m, o, "world")
    for name in sorted(o.truth.X_WO):
        p = m.parts.add(name=name, kind=o.truth.kinds[name])
        set_pose(p.X_WO, o.truth.X_WO[name])
        if name in o.truth.p_W_com:
            set_vec3(p.p_W_com, o.truth.p_W_com[name])
    return m


def truth_grasp_msg(o: StepOutput) -> truth_pb2.GraspTruth:
    m = truth_pb2.GraspTruth(part=o.truth.grasped)
    _header(m, o, "gripper_G")
    if o.truth.grasped:
        set_pose(m.X_GO, o.truth.X_GO)
        m.phi_S[:] = o.truth.phi_S.tolist()
    return m


def joint_command(msg: robot_pb2.RobotCommand) -> JointCommand:
    """A RobotCommand as the emulator's JointCommand (a wrong length becomes a MALFORMED fault there)."""
    q = np.array(msg.position_rad, dtype=float)
    qd = np.array(msg.velocity_radps, dtype=float) if len(msg.velocity_radps) else None
    qdd = np.array(msg.acceleration_radps2, dtype=float) if len(msg.acceleration_radps2) == 6 else None
    return JointCommand(int(msg.header.step), q, qd, acceleration_radps2=qdd)


def gripper_command(msg: robot_pb2.GripperCommand) -> GripperCommand:
    return GripperCommand(close=msg.action == robot_pb2.GripperCommand.CLOSE)
