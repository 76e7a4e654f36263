"""A controller that answers no step for 100 ms, against the emulator's real-time drives.

On this project's 2-vCPU virtual machine the host takes a vCPU away for 100 ms at a time when the
guest keeps both busy (two busy loops beside the cell: 18 such gaps in 40 s for a SCHED_FIFO thread
that needs no CPU at all), so no priority inside the guest keeps the controller on time. The drives
extrapolate its last command for 25 steps (50 ms), then stop on their setpoint and say so
(``RobotState.holding``). Before, the controller's first command after the gap was 100 ms further
along its trajectory: a jump the drives refused, a drive fault and a failed attempt. Now the motion
under way resumes from where the drives hold, planned again from rest, and reaches its target."""
from __future__ import annotations

import numpy as np

from binpick.cell.cell import load_cell
from experiments.inproc_cell import sensor_frame_of
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.known_part.estimation_step import excite_in_place
from services.estimation.motion import SinusoidalExcitation
from services.estimation.primitives import move_joints, move_linear
from sim.commands import Command, FaultCode, JointCommand
from sim.config import DriveLimits, EmulatorConfig
from sim.emulator import CellEmulator

STALL_STEPS = 50  # 100 ms: what the host takes away at a time
DRIVES = DriveLimits(max_command_age_steps=25, extrapolate_missing_steps=25)  # the real-time emulator's defaults
DQ_RAD = np.array([0.5, -0.25, 0.3, 0.2, 0.4, 0.8])
DOWN_M = 0.08


def _program(targets: dict):
    def program(ctl: Controller):
        q_goal = targets.setdefault("q_goal", ctl.setpoint.position_rad + DQ_RAD)  # a restart after a fault: the same goal
        targets["joint_move"] = yield from move_joints(ctl, q_goal)
        targets["q_after_joint_move"] = ctl.setpoint.position_rad.copy()
        X_goal = ctl.arm.X_WG(q_goal)
        X_goal[2, 3] -= DOWN_M
        targets["X_goal"] = X_goal
        targets["linear_move"] = yield from move_linear(ctl, X_goal)
        targets["X_after_linear_move"] = ctl.arm.X_WG(ctl.setpoint.position_rad)
        return "program ended"
    return program


def _run(stall_starts: list[int], tell_holding: bool, steps: int = 4000):
    """The controller against the emulator's real-time drives; it sees nothing (and sends nothing)
    for STALL_STEPS from each of ``stall_starts``, then the newest step, as the service does."""
    emulator = CellEmulator(EmulatorConfig(depth=False, seed=1, drive=DRIVES))
    targets: dict = {}
    ctl = Controller(ArmModel(load_cell()), ControllerConfig(), _program(targets), lockstep=False)
    command, holding_seen, faults = None, 0, []
    for n in range(steps):
        o = emulator.step(command)
        command = None
        if any(s <= n < s + STALL_STEPS for s in stall_starts):
            continue  # the controller's CPU is gone: no frame read, no command sent
        if o.robot.fault.code != FaultCode.NONE:
            faults.append(o.robot.fault.message)
            ctl.on_drive_fault(o.robot.fault.step, o.robot.fault.message, o.robot.setpoint_rad.copy())
        if o.robot.holding:
            holding_seen += 1
            if tell_holding:
                ctl.on_drives_holding(o.step, o.robot.setpoint_rad.copy())
        out = ctl.on_frame(sensor_frame_of(o))
        command = Command(JointCommand(out.step, out.position_rad, out.velocity_rad_s, out.reset_fault,
                                       out.acceleration_rad_s2))
        if ctl.finished:
            break
    return ctl, emulator, targets, holding_seen, faults


# one stall at speed in the joint move, one in the straight-line move
STALLS = [150, 700]


def test_the_motion_resumes_from_the_drives_hold_without_a_fault():
    ctl, emulator, targets, holding_seen, faults = _run(STALLS, tell_holding=True)
    assert holding_seen >= len(STALLS)  # the drives stopped each time
    assert faults == [] and emulator.n_faults == 0
    assert ctl.counters["resumed_from_drive_hold"] == len(STALLS)
    assert ctl.finish_reason == "program ended"
    assert targets["joint_move"] == "done" and targets["linear_move"] == "done"
    np.testing.assert_allclose(targets["q_after_joint_move"], targets["q_goal"], atol=1e-9)
    np.testing.assert_allclose(targets["X_after_linear_move"][:3, 3], targets["X_goal"][:3, 3], atol=1e-6)


def test_without_the_drives_report_the_same_stalls_are_drive_faults():
    """The case is real: the controller going on along its trajectory after each gap jumps."""
    _, emulator, _, holding_seen, faults = _run(STALLS, tell_holding=False)
    assert holding_seen >= len(STALLS)
    assert emulator.n_faults >= 1 and any("jump" in f for f in faults)


def test_a_gap_within_the_drives_extrapolation_needs_no_resume():
    """20 ms without a command: the drives go on along the last one and the controller catches up."""
    emulator = CellEmulator(EmulatorConfig(depth=False, seed=1, drive=DRIVES))
    targets: dict = {}
    ctl = Controller(ArmModel(load_cell()), ControllerConfig(), _program(targets), lockstep=False)
    command = None
    for n in range(4000):
        o = emulator.step(command)
        command = None
        if 150 <= n < 160:
            continue
        assert not o.robot.holding or n == 0  # (before the first command the drives hold)
        if o.robot.holding:
            ctl.on_drives_holding(o.step, o.robot.setpoint_rad.copy())
        out = ctl.on_frame(sensor_frame_of(o))
        command = Command(JointCommand(out.step, out.position_rad, out.velocity_rad_s, out.reset_fault,
                                       out.acceleration_rad_s2))
        if ctl.finished:
            break
    assert emulator.n_faults == 0 and ctl.finish_reason == "program ended"
    assert "resumed_from_drive_hold" not in ctl.counters


def test_an_excitation_in_place_stopped_by_the_drives_returns_to_its_start():
    emulator = CellEmulator(EmulatorConfig(depth=False, seed=1, drive=DRIVES))
    result: dict = {}
    excitation = SinusoidalExcitation(joints=(3, 4, 5), amplitude_rad=np.array([[0.2], [0.2], [0.4]]),
                                      frequency_hz=np.array([[1.5], [1.2], [1.8]]), phase_rad=np.zeros((3, 1)))

    def program(ctl: Controller):
        result["q0"] = ctl.setpoint.position_rad.copy()
        result["outcome"] = yield from excite_in_place(ctl, excitation, 1.5)
        result["q_end"] = ctl.setpoint.position_rad.copy()
        return "program ended"

    ctl = Controller(ArmModel(load_cell()), ControllerConfig(), program, lockstep=False)
    command = None
    for n in range(3000):
        o = emulator.step(command)
        command = None
        if 300 <= n < 300 + STALL_STEPS:
            continue
        if o.robot.holding:
            ctl.on_drives_holding(o.step, o.robot.setpoint_rad.copy())
        out = ctl.on_frame(sensor_frame_of(o))
        command = Command(JointCommand(out.step, out.position_rad, out.velocity_rad_s, out.reset_fault,
                                       out.acceleration_rad_s2))
        if ctl.finished:
            break
    assert emulator.n_faults == 0 and ctl.counters["resumed_from_drive_hold"] == 1
    assert result["outcome"] == "done"
    np.testing.assert_allclose(result["q_end"], result["q0"], atol=1e-9)
