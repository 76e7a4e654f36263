"""The arm: parameters, forward and inverse kinematics, gravity torques and joint deflection (shared by
emulator, controller, estimator)."""

from binpick.robot.deflection import joint_deflection, link_angles, motor_angles
from binpick.robot.errors import JointLimitViolation, RobotKinematicsError, UnreachablePose
from binpick.robot.forward import (
    ToolMotion,
    forward_kinematics,
    geometric_jacobian,
    joint_axes_at_zero,
    link_frames,
    tool_acceleration,
    tool_motion,
    tool_twist,
)
from binpick.robot.gravity import gravity_torques
from binpick.robot.inverse import (
    check_joint_limits,
    inverse_kinematics,
    inverse_kinematics_all,
    joint_distance,
)
from binpick.robot.parameters import RX60, ArmParameters, LinkParameters, Primitive

__all__ = [
    "RX60",
    "ArmParameters",
    "LinkParameters",
    "Primitive",
    "JointLimitViolation",
    "RobotKinematicsError",
    "UnreachablePose",
    "ToolMotion",
    "forward_kinematics",
    "geometric_jacobian",
    "joint_axes_at_zero",
    "link_frames",
    "tool_acceleration",
    "tool_motion",
    "tool_twist",
    "gravity_torques",
    "joint_deflection",
    "link_angles",
    "motor_angles",
    "check_joint_limits",
    "inverse_kinematics",
    "inverse_kinematics_all",
    "joint_distance",
]
