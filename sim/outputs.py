"""What one emulator step produces: sensor samples with one stamp and step index, and ground truth."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.commands import Fault


@dataclass(frozen=True)
class RobotStateSample:
    position_rad: np.ndarray  # encoder (motor side), quantised
    velocity_radps: np.ndarray  # encoder difference over the cycle
    effort_nm: np.ndarray  # drive torques
    setpoint_rad: np.ndarray  # the setpoint the drives track this cycle
    fault: Fault
    commands_received: int
    commands_held: int  # late or missing commands (last setpoint held)
    commands_refused: int
    holding: bool = False  # real time: stopped on the setpoint for want of a command (no fault)
    last_command_age_steps: int = 0  # real time: how late the last command taken arrived


@dataclass(frozen=True)
class GripperSample:
    phase: str  # "open", "closed", "opening", "closing" (binpick.v1.GripperState.Phase)
    width_m: float  # inner distance between the jaws


@dataclass(frozen=True)
class DepthFrame:
    """A Kinect frame: uint16 millimetres (0 = invalid) in the optical frame of the camera."""

    frame_index: int
    step: int
    stamp_ns: int
    depth_mm: np.ndarray


@dataclass(frozen=True)
class Truth:
    """Ground truth for evaluators and tests only (published on sim/truth keys)."""

    X_WO: dict  # part name -> 4x4 pose in W
    kinds: dict  # part name -> kind
    grasped: str  # name of the held part ("" when none)
    X_GO: np.ndarray | None  # pose of the held part in the gripper frame G
    phi_S: np.ndarray | None  # true phi of the held part in S
    phi_gripper_S: np.ndarray  # true phi of the wrist load without a part (jaws where they are)
    X_WG: np.ndarray
    X_WS: np.ndarray
    wrench_mj: np.ndarray  # MuJoCo's own force/torque sensor at S (+V phi of everything beyond S)
    a_S: np.ndarray  # classic linear acceleration of the S origin, in S
    g_S: np.ndarray
    w_S: np.ndarray
    alpha_S: np.ndarray
    q_link_rad: np.ndarray  # link-side joint angles (motor + structural deflection)
    jr3_offset: np.ndarray  # the JR3's bias + drift in this sample (6,)
    p_W_com: dict = field(default_factory=dict)  # part name -> centre of mass in W (O may lie off the part)
    feeder_taken: dict = field(default_factory=dict)  # part name -> X_WO when the feeder's shuttle took it


@dataclass(frozen=True)
class StepOutput:
    """All samples of one 2 ms step (same stamp_ns and step index)."""

    step: int
    stamp_ns: int
    robot: RobotStateSample
    jr3_force_n: np.ndarray
    jr3_torque_nm: np.ndarray
    jr3_accel_mps2: np.ndarray
    jr3_angaccel_radps2: np.ndarray
    imu_gyro_radps: np.ndarray
    imu_accel_mps2: np.ndarray
    gripper: GripperSample
    depth: DepthFrame | None
    truth: Truth = field(repr=False)
