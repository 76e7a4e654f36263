"""A controller that answers no step for 100 ms, against the emulator's real-time drives.

On this project's 2-vCPU virtual machine the host takes a vCPU away for 100 ms at a time when the
guest keeps both busy (two busy loops beside the cell: 12 such gaps in 40 s for a SCHED_FIFO thread
that needs no CPU at all), so no priority inside the guest keeps the controller on time. The drives
extrapolate its last command for 25 steps (50 ms), then stop on their setpoint and say so
(``RobotState.holding``). Before, the controller's first command after the gap was 100 ms further
along its trajectory: a jump the drives refused, a drive fault and a failed attempt. Now the motion
under way resumes from where the drives hold, planned again from rest, and reaches its target."""
from __future__ import annotations

from collections import deque

import numpy as np

from binpick.cell.cell import load_cell
from experiments.inproc_cell import sensor_frame_of
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.drive_hold import DriveHoldReports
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


def _run(stall_starts: list[int], tell_holding: bool = True, steps: int = 4000, stall_steps: int = STALL_STEPS,
         backlog: bool = False, command_delay_steps: int = 0, program=None, slow_cycles: bool = False):
    """The controller against the emulator's real-time drives; it sees nothing (and sends nothing)
    for ``stall_steps`` from each of ``stall_starts``. Then, as the service does, it answers the
    newest frame, or with ``backlog`` the frames it missed, two a step, oldest first (its sensor
    reader behind the drives' newest report, which it sees at once). Commands reach the drives
    ``command_delay_steps`` after the next step; they take the newest that has arrived. The program
    is a joint move and a straight line (``program``: another, given what it fills in). With
    ``slow_cycles`` each stall is one cycle that takes that long: the frame at its start is read and
    answered, the answer reaching the drives at the stall's end."""
    emulator = CellEmulator(EmulatorConfig(depth=False, seed=1, drive=DRIVES))
    targets: dict = {}
    ctl = Controller(ArmModel(load_cell()), ControllerConfig(), (program or _program)(targets), lockstep=False)
    frames: deque = deque()
    in_flight: deque = deque()  # (step it arrives at, command)
    holding_seen, faults, holds = 0, [], DriveHoldReports()
    for n in range(steps):
        command = None
        while in_flight and in_flight[0][0] <= n:
            command = in_flight.popleft()[1]
        o = emulator.step(command)
        frames.append(o)
        if o.robot.fault.code != FaultCode.NONE and (not faults or faults[-1] != o.robot.fault.message):
            faults.append(o.robot.fault.message)
        holding_seen += bool(o.robot.holding)
        holds.on_state(o.step, o.robot.holding, o.robot.setpoint_rad.copy(), o.robot.last_command_age_steps)  # the reader sees every state at once
        slow = slow_cycles and n in stall_starts  # a slow cycle still reads its first frame
        if not slow and any(s <= n < s + stall_steps for s in stall_starts):
            continue  # the controller's CPU is gone: no frame read, no command sent
        taken = [frames.popleft() for _ in range(min(2, len(frames)))] if backlog else [frames.pop()]
        if not backlog:
            frames.clear()
        for f in taken:
            if o.robot.fault.code != FaultCode.NONE:
                ctl.on_drive_fault(o.robot.fault.step, o.robot.fault.message, o.robot.setpoint_rad.copy())
            if tell_holding and (hold := holds.for_frame(f.step)) is not None:
                ctl.on_drives_holding(*hold)
            out = ctl.on_frame(sensor_frame_of(f))
            arrives = n + (stall_steps if slow else 1) + command_delay_steps
            in_flight.append((arrives, Command(JointCommand(
                out.step, out.position_rad, out.velocity_rad_s, out.reset_fault, out.acceleration_rad_s2))))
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


def test_frames_behind_the_drives_report_do_not_run_the_motion_on_while_the_drives_hold():
    """After a stall the sensor reader can be behind: the controller answers frames of 60 steps ago
    while robot/state already says the drives hold. Commands for those frames are too old for the
    drives, so the hold goes on; had the resumed motion run on meanwhile, the first command young
    enough to be taken (3 steps late here) would be tens of cycles along it: a jump (a drive fault
    in a starved real-time pile, 0.01 rad in joint 3). Every frame the drives hold for starts the
    motion afresh from their setpoint, so it reaches its targets without a fault."""
    ctl, emulator, targets, holding_seen, faults = _run(STALLS, tell_holding=True, stall_steps=60, backlog=True,
                                                        command_delay_steps=3)
    assert holding_seen >= len(STALLS)
    assert faults == [] and emulator.n_faults == 0
    assert ctl.counters["resumed_from_drive_hold"] == len(STALLS)  # each hold counted once, however many frames it held for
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
    ctl, emulator, targets, holding_seen, faults = _run([150], stall_steps=10)
    assert holding_seen == 1  # only before the first command, as the drives should
    assert faults == [] and emulator.n_faults == 0 and ctl.finish_reason == "program ended"
    assert "resumed_from_drive_hold" not in ctl.counters


def _excitation_in_place(result: dict):
    excitation = SinusoidalExcitation(joints=(3, 4, 5), amplitude_rad=np.array([[0.2], [0.2], [0.4]]),
                                      frequency_hz=np.array([[1.5], [1.2], [1.8]]), phase_rad=np.zeros((3, 1)))

    def program(ctl: Controller):
        result["q0"] = ctl.setpoint.position_rad.copy()
        result["outcome"] = yield from excite_in_place(ctl, excitation, 1.5)
        result["q_end"] = ctl.setpoint.position_rad.copy()
        return "program ended"
    return program


def test_an_excitation_in_place_stopped_by_the_drives_returns_to_its_start():
    ctl, emulator, result, _, faults = _run([300], steps=3000, program=_excitation_in_place)
    assert faults == [] and emulator.n_faults == 0 and ctl.counters["resumed_from_drive_hold"] == 1
    assert result["outcome"] == "done"
    np.testing.assert_allclose(result["q_end"], result["q0"], atol=1e-9)


def test_the_hold_applies_to_frames_up_to_its_last_report_and_to_frames_behind_the_reports():
    holds = DriveHoldReports(max_lag_steps=3)
    q = np.arange(6.0)
    holds.on_state(100, True, q)
    assert holds.for_frame(90)[0] == 100 and holds.for_frame(100)[0] == 100
    holds.on_state(110, False, q, command_age_steps=1)  # the drives follow again; the frames still lag
    assert holds.for_frame(105) is not None  # 5 steps behind the newest report
    assert holds.for_frame(108) is None  # current: the motion goes on, and the hold is over
    assert holds.for_frame(101) is None
    holds.on_state(200, True, q)
    holds.on_state(210, False, q, command_age_steps=12)  # frames current, but the commands arrive 12 steps late
    assert holds.for_frame(210) is not None and holds.for_frame(449) is not None
    assert holds.for_frame(450) is None  # moving on after 0.5 s all the same
    holds.on_state(500, True, q)
    holds.on_state(501, False, q, command_age_steps=2)
    assert holds.for_frame(501) is None
    holds.on_state(520, True, q + 1)
    np.testing.assert_array_equal(holds.for_frame(520)[1], q + 1)
    # the drives moved off the hold's setpoint while the commands still came late (a fault, held
    # 6 mrad on): the hold is over, or the controller's recovery and its resume would alternate
    holds.on_state(600, True, q)
    holds.on_state(610, False, q + 2e-6, command_age_steps=12)  # restarting from it: still the hold
    assert holds.for_frame(610) is not None
    holds.on_state(611, False, q + 0.006, command_age_steps=12)
    assert holds.for_frame(611) is None and holds.for_frame(605) is None


def test_a_cycle_that_takes_20_ms_answers_late_and_the_next_catches_up_without_a_fault():
    """One slow cycle (a pick's planning, a page fault): its answer reaches the drives 10 steps late
    and the drives place it by its age along its velocity and acceleration; the next command, on the
    newest frame, is 10 cycles further along the jerk-limited trajectory than that placing guessed.
    Seen in `binpick bench faults`: "joint 1 velocity step -0.0415 rad/s in one cycle (-20.8 rad/s^2,
    limit 8.0)" at the start of a motion. The drives take the command after such a placed one, like
    the one after their own extrapolation, for its velocity alone."""
    slow = [1, 40, 90, 160, 260, 420, 650, 800, 1000]  # motion starts and phases of changing jerk
    ctl, emulator, targets, holding_seen, faults = _run(slow, stall_steps=10, slow_cycles=True)
    assert faults == [] and emulator.n_faults == 0
    assert emulator.n_late_applied >= len(slow) - 2  # placed by their age (not the first, nor one after the program ended)
    assert targets["joint_move"] == "done" and targets["linear_move"] == "done"
    np.testing.assert_allclose(targets["q_after_joint_move"], targets["q_goal"], atol=1e-9)

