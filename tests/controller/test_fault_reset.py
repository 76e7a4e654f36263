"""A drive fault is left only when a command asks for it: the controller asks after it planned
again from the held setpoint (real time), and on every command in lockstep (no fault feedback there)."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from binpick.cell.cell import load_cell
from binpick.msgs.v1 import robot_pb2
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import RESET_FAULT_STEPS, Controller
from services.estimation.programs.unknown_objects import unknown_objects
from sim.service import Inbox
from tests.controller.test_cycle_logic import PARTS, KinematicCell


def _step(ctl, cell):
    out = ctl.on_frame(cell.frame())
    cell.apply(out)
    return out


def test_real_time_commands_ask_to_leave_a_fault_only_after_a_recovery():
    arm = ArmModel(load_cell())
    cell = KinematicCell(arm, PARTS[:1])
    ctl = Controller(arm, ControllerConfig(), unknown_objects, lockstep=False)
    assert not any(_step(ctl, cell).reset_fault for _ in range(200))
    held = cell.q.copy()
    ctl.on_drive_fault(cell.step - 1, "joint 1 jump", q_held_rad=held)
    asked = [(cell.step, _step(ctl, cell).reset_fault) for _ in range(RESET_FAULT_STEPS + 10)]
    recovered_at = asked[0][0]
    assert all(flag == (step <= recovered_at + RESET_FAULT_STEPS) for step, flag in asked), asked
    # the drives still report the fault recovered from (none of the asking commands reached them): ask again
    ctl.on_drive_fault(recovered_at - 1, "joint 1 jump", q_held_rad=held)
    assert all(_step(ctl, cell).reset_fault for _ in range(RESET_FAULT_STEPS))
    assert ctl.counters["drive_fault_recoveries"] == 1   # no second replanning for the same fault


def test_lockstep_commands_always_ask():
    arm = ArmModel(load_cell())
    cell = KinematicCell(arm, PARTS[:1])
    ctl = Controller(arm, ControllerConfig(), unknown_objects, lockstep=True)
    assert all(_step(ctl, cell).reset_fault for _ in range(50))


def test_the_emulator_takes_reset_fault_from_the_command_not_for_granted():
    inbox = Inbox()
    for asked in (False, True):
        msg = robot_pb2.RobotCommand(position_rad=np.zeros(6).tolist(), reset_fault=asked)
        msg.header.step = 7
        inbox.on_robot_command(SimpleNamespace(msg=msg))
        assert inbox.latest_joint.reset_fault is asked
