"""Real time on a busy machine: frames reach the controller several steps apart. The setpoints the
drives accept must still form a motion they can follow (the emulator's own setpoint check), which
needs the trajectory to stay on sim time rather than advance one cycle per answered frame."""
from __future__ import annotations

import numpy as np

import services.estimation.controller as controller_module
from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.programs.unknown_objects import unknown_objects
from sim.commands import FaultCode, check_setpoint
from sim.config import DriveLimits
from tests.controller.test_cycle_logic import DT_NS, PARTS, KinematicCell

SKIPS = (1, 3, 1, 2, 1, 1, 4)  # steps between the frames the controller gets to answer


def _accepted_setpoints(monkeypatch=None, max_catch_up: int | None = None, steps: int = 3000):
    if max_catch_up is not None:
        monkeypatch.setattr(controller_module, "_MAX_CATCH_UP_CYCLES", max_catch_up)
    arm = ArmModel(load_cell())
    cell = KinematicCell(arm, PARTS[:1])
    ctl = Controller(arm, ControllerConfig(), unknown_objects, lockstep=False)
    accepted = []
    n = 0
    while cell.step < steps:
        frame = cell.frame()
        if ctl.vision.pending_stamp_ns is not None and frame.stamp_ns >= ctl.vision.pending_stamp_ns + 5 * 33 * 1_000_000:
            ctl.deliver_vision(cell.vision(ctl.vision.pending_stamp_ns))
        out = ctl.on_frame(frame)
        accepted.append((frame.step, out.position_rad.copy()))
        cell.apply(out)  # the command answering frame.step is accepted ...
        skip = SKIPS[n % len(SKIPS)]
        cell.step += skip - 1  # ... then the drives hold it while the controller is busy
        cell.qd = np.zeros(6)
        n += 1
    return ctl, accepted


def _faults(accepted, arm_params) -> list[str]:
    drive = DriveLimits()
    v_max, a_max = np.array(arm_params.velocity_limit_rad_s), np.array(arm_params.acceleration_limit_rad_s2)
    faults = []
    (s_last, q_last), v_last = accepted[0], np.zeros(6)
    for s, q in accepted[1:]:
        dt = (s - s_last) * DT_NS * 1e-9
        f = check_setpoint(q, None, q_last, v_last, arm_params.lower, arm_params.upper, v_max, a_max, dt,
                           drive.velocity_margin, drive.acceleration_margin, s)
        if f.code != FaultCode.NONE:
            faults.append(f.message)
            v_last = np.zeros(6)
        else:
            v_last = (q - q_last) / dt
            s_last, q_last = s, q
    return faults


def test_setpoints_after_skipped_frames_stay_on_sim_time():
    ctl, accepted = _accepted_setpoints()
    moved = max(np.abs(q - accepted[0][1]).max() for _, q in accepted)
    assert moved > 0.3  # the arm really travelled (rad)
    assert _faults(accepted, ctl.arm.params) == []
    skipped = sum(b[0] - a[0] - 1 for a, b in zip(accepted, accepted[1:]))
    assert ctl.counters["catch_up_cycles"] == skipped > 0


def test_without_catching_up_the_drives_would_refuse(monkeypatch):
    ctl, accepted = _accepted_setpoints(monkeypatch, max_catch_up=1)
    assert _faults(accepted, ctl.arm.params)  # what the realtime demo hit before: "velocity step ... in one cycle"


SETTLING_RAD = np.array([0.0, 0.018, -0.01, 0.0, 0.005, 0.0])  # encoders still catching up with the held setpoint


def test_a_drive_fault_restarts_the_program_from_the_held_setpoint():
    """The drives refused a setpoint and held (a stall in real time): the controller ends the open
    attempt as failed, plans again from the setpoint the drives hold (not from the encoders of an
    arm still settling onto it: the demo's drives refused 15 restarts in a row that way) and the
    program clears the bin anyway."""
    arm = ArmModel(load_cell())
    cell = KinematicCell(arm, PARTS[:2])
    ctl = Controller(arm, ControllerConfig(), unknown_objects, lockstep=False)
    events, frozen_q, after = [], None, None
    for n in range(60000):
        frame = cell.frame()
        if ctl.vision.pending_stamp_ns is not None and frame.stamp_ns >= ctl.vision.pending_stamp_ns + 5 * 33 * 1_000_000:
            ctl.deliver_vision(cell.vision(ctl.vision.pending_stamp_ns))
        if n == 1500:  # mid-cycle: the drives stop taking commands for 20 steps, then report why
            frozen_q = cell.q.copy()
        if frozen_q is not None and 1500 <= n < 1520:
            cell.q = frozen_q + SETTLING_RAD * (1520 - n) / 20
            out = ctl.on_frame(cell.frame())
            events.extend(out.events)
            cell.step += 1
            cell.qd = np.zeros(6)
            if n == 1519:
                ctl.on_drive_fault(frame.step - 19, "joint 1 jump in 2.0 ms", q_held_rad=frozen_q)
                cell.q = frozen_q + SETTLING_RAD / 20
            continue
        out = ctl.on_frame(frame)
        events.extend(out.events)
        if n == 1520:
            after = out.position_rad.copy()
        cell.apply(out)
        if out.finished:
            break
    assert ctl.counters["drive_fault_recoveries"] == 1
    assert any(e.phase == "run" and "drive fault" in e.detail for e in events)
    # the first setpoint after the fault starts at the held setpoint, not at the encoders nor where the old trajectory was
    assert np.abs(after - frozen_q).max() < 1e-4
    assert ctl.finish_reason == "bin empty" and cell.placed == 2
