"""Real time on a starved machine: vision slower than the controller's timeout, and drive faults
one after another. Before, a request asked again after the timeout superseded the one vision was
still computing and asked for new frames, so a vision service slower than the timeout never
answered one (a real-time pile with two busy loops placed nothing after its third part); and a
drive fault restarted the program and its count of failed attempts, so a run whose every attempt
ended in a drive fault never ended (14 in a row)."""
from __future__ import annotations

import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import DRIVE_FAULT_DETAIL, Controller
from services.estimation.programs.unknown_objects import unknown_objects
from tests.controller.test_cycle_logic import PARTS, KinematicCell

SLOW_VISION_S = 3.5  # each reply comes this long after its request: past the 2 s timeout


def _realtime_run(config: ControllerConfig, parts, steps: int, on_out=None, vision_delay_s: float = SLOW_VISION_S):
    """The program in real time against the kinematic cell; vision answers every request
    ``vision_delay_s`` after it. Returns (controller, cell, requests sent, events)."""
    arm = ArmModel(load_cell())
    cell = KinematicCell(arm, parts)
    ctl = Controller(arm, config, unknown_objects, lockstep=False)
    requests, due, events = [], [], []
    for n in range(steps):
        frame = cell.frame()
        for stamp_ns in [s for s in due if frame.stamp_ns >= s + vision_delay_s * 1e9]:
            due.remove(stamp_ns)
            ctl.deliver_vision(cell.vision(stamp_ns))
        out = ctl.on_frame(frame)
        events.extend(out.events)
        if out.vision_request is not None:
            requests.append(out.vision_request)
            due.append(out.vision_request.stamp_ns)
        if on_out is not None:
            on_out(ctl, cell, out)
        cell.apply(out)  # and steps on
        if out.finished:
            break
    return ctl, cell, requests, events


def test_vision_slower_than_the_timeout_still_gets_the_pile_cleared():
    ctl, cell, requests, _ = _realtime_run(ControllerConfig(), PARTS, steps=60000)
    assert ctl.counters.get("vision_timeouts", 0) > 0  # the case: every request timed out once
    assert ctl.finish_reason == "bin empty" and cell.placed == len(PARTS)
    # a request asked again asks for the frames of the one it repeats, with its exclusions
    for first, again in zip(requests, requests[1:]):
        if again.stamp_ns - first.stamp_ns <= 1e9 * (ctl.config.vision_timeout_s + 0.01):
            assert again.frames_from_ns == first.frames_from_ns
            assert again.exclude_radius_m == first.exclude_radius_m and len(again.exclude_p_W) == len(first.exclude_p_W)


def test_a_late_reply_to_an_older_wait_is_not_taken():
    """Only the requests of the current wait are answerable: a reply to a request whose wait ended
    (its pose already used) is ignored."""
    ctl, _, _, _ = _realtime_run(ControllerConfig(), PARTS[:1], steps=60000)
    assert ctl.counters.get("vision_replies_ignored", 0) >= 1  # the repeated request of a finished wait


def test_drive_faults_count_towards_the_end_of_the_run():
    """Every attempt ends in a drive fault shortly after it starts: the run stops after
    max_consecutive_failures of them, as it would after that many failed grasps."""
    def fault_after_each_start(ctl, cell, out):
        for e in out.events:
            if e.phase == "approach" and e.edge == "start":
                ctl.on_drive_fault(out.step, "joint 2 velocity step in one cycle", q_held_rad=out.position_rad.copy())

    config = ControllerConfig()
    ctl, cell, _, events = _realtime_run(config, PARTS * 3, steps=120000, on_out=fault_after_each_start, vision_delay_s=0.2)
    ends = [e.detail for e in events if e.phase == "attempt" and e.edge == "end"]
    assert ends == [DRIVE_FAULT_DETAIL] * config.max_consecutive_failures
    assert ctl.counters["drive_fault_recoveries"] == config.max_consecutive_failures
    assert ctl.finished and ctl.finish_reason.startswith(f"stopped after {config.max_consecutive_failures} failed attempts in a row")
    assert cell.placed == 0


def test_a_placed_part_between_drive_faults_starts_the_count_again():
    faulted = []

    def fault_every_other_attempt(ctl, cell, out):
        for e in out.events:
            if e.phase == "attempt" and e.edge == "start":
                faulted.append(len(faulted) % 2 == 0)
            if e.phase == "approach" and e.edge == "start" and faulted and faulted[-1]:
                ctl.on_drive_fault(out.step, "joint 2 velocity step in one cycle", q_held_rad=out.position_rad.copy())

    ctl, cell, _, events = _realtime_run(ControllerConfig(), PARTS, steps=120000, on_out=fault_every_other_attempt, vision_delay_s=0.2)
    ends = [e.detail for e in events if e.phase == "attempt" and e.edge == "end"]
    assert ends.count(DRIVE_FAULT_DETAIL) == ctl.counters["drive_fault_recoveries"] >= 3
    assert ctl.finish_reason == "bin empty" and cell.placed == len(PARTS)
    assert np.all(np.isfinite(ctl.setpoint.position_rad))


def test_a_fault_reported_ahead_of_the_frames_is_recovered_from_once():
    """robot/state can report a fault at a step the controller has not answered yet (its frames are
    behind on a starved machine); the same fault reported again after the recovery is not a second one."""
    reported = []

    def fault_once_ahead(ctl, cell, out):
        if out.step == 600 and not reported:
            for _ in range(2):  # the drives report their held fault on every robot/state
                ctl.on_drive_fault(out.step + 7, "joint 1 velocity step in one cycle", q_held_rad=out.position_rad.copy())
            reported.append(out.step)
        elif reported and out.step == reported[0] + 3:
            ctl.on_drive_fault(reported[0] + 7, "joint 1 velocity step in one cycle", q_held_rad=out.position_rad.copy())

    ctl, cell, _, _ = _realtime_run(ControllerConfig(), PARTS[:1], steps=60000, on_out=fault_once_ahead, vision_delay_s=0.2)
    assert ctl.counters["drive_fault_recoveries"] == 1
    assert ctl.finish_reason == "bin empty" and cell.placed == 1
