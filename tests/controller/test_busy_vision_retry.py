"""Pipelined: a reply without a pose that comes in while the arm is still carrying the last part asks
again at once, so the robot has its next pose when the place ends instead of stopping to ask."""
from __future__ import annotations

from services.estimation.config import ControllerConfig
from services.estimation.vision_link import VisionPose
from tests.controller.test_cycle_logic import PARTS, KinematicCell, dead_times, run_cell


class FlakyVisionCell(KinematicCell):
    """Vision answers "no valid pose" to the requests numbered in ``no_pose_at`` (0-based), as Kinect
    noise at a threshold does now and then, and a pose otherwise."""

    def __init__(self, arm, parts, no_pose_at: set[int]):
        super().__init__(arm, parts)
        self.no_pose_at = no_pose_at
        self.requests = 0

    def vision(self, request_stamp_ns: int) -> VisionPose:
        n, self.requests = self.requests, self.requests + 1
        if n in self.no_pose_at:
            return VisionPose("no valid pose", request_stamp_ns, request_stamp_ns + 3 * 33_333_334, reason="no hypothesis passed")
        return super().vision(request_stamp_ns)


def run(config: ControllerConfig, no_pose_at: set[int]):
    ctl, cell, _, events = run_cell(config, PARTS, make_cell=lambda arm, parts: FlakyVisionCell(arm, parts, no_pose_at))
    return ctl, cell, events


def test_a_reply_without_a_pose_during_the_transfer_asks_again_at_once():
    # request 0: the first pose; request 1: asked during the first transfer, answers no pose
    ctl, cell, events = run(ControllerConfig(), {1})
    assert cell.placed == len(PARTS) and ctl.finish_reason == "bin empty"
    asked_again = [t for t, e in events if e.phase == "vision_request" and e.detail.startswith("no valid pose while the arm is busy")]
    first_transfer_end = next(t for t, e in events if e.phase == "transfer" and e.edge == "end")
    assert len(asked_again) == 1 and asked_again[0] < first_transfer_end
    # the robot never waited after a place: the second request's pose was ready in time
    assert all(w == 0.0 for w in dead_times(events)[1:])


def test_the_sequential_baseline_is_unchanged():
    # the robot waits after the place, and a reply without a pose is one more wait, a shorter one:
    # the arm stayed out of view, so vision may use the frames taken since the reply's
    ctl, cell, events = run(ControllerConfig(sequential=True), {1})
    assert cell.placed == len(PARTS)
    assert not any(e.phase == "vision_request" for _, e in events)
    waits = dead_times(events)
    assert len(waits) == len(PARTS) + 2 and all(w > 0.05 for w in waits)
    assert waits[2] < waits[1] == waits[3]  # the wait after "no valid pose" against an ordinary one


def test_replies_without_a_pose_still_end_a_hopeless_run():
    # every request after the first says no pose: the run ends after max_consecutive_failures of them
    cfg = ControllerConfig(max_consecutive_failures=4)
    ctl, cell, events = run(cfg, set(range(1, 100)))
    assert cell.placed == 1
    assert ctl.finish_reason.startswith("no graspable part (no valid pose")
    no_pose = [e for _, e in events if (e.phase == "wait_vision" and e.edge == "end" and e.detail == "no valid pose")
               or (e.phase == "vision_request" and "while the arm is busy" in e.detail)]
    assert len(no_pose) == cfg.max_consecutive_failures


def test_replies_without_a_pose_and_failed_attempts_are_counted_apart():
    # three replies without a pose after the first place, then a pose on a part the jaws cannot hold
    # (massless): the pose resets vision's count, so the run ends on four failed attempts in a row,
    # not on the first failure (3 replies and 1 failure were once counted as four failures in a row)
    cfg = ControllerConfig(max_consecutive_failures=4)
    parts = [PARTS[0], (0.30, -0.05, 0.08, 0.0)]
    ctl, cell, _, events = run_cell(cfg, parts, make_cell=lambda arm, p: FlakyVisionCell(arm, p, {1, 2, 3}))
    assert cell.placed == 1
    failed = [e for _, e in events if e.phase == "attempt" and e.edge == "end" and e.detail.startswith("failed")]
    assert len(failed) == 4
    assert ctl.finish_reason == "stopped after 4 failed attempts in a row"
