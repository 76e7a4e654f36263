"""The controller's vision link in lockstep: a reply takes effect when its n frames are in plus the
vision latency, counted from the first frame the request allows (its own time unless it allows
frames vision already holds)."""
import numpy as np

from services.estimation.setpoint import VisionRequestOut
from services.estimation.vision_link import FRAME_PERIOD_NS, STEP_NS, VisionLink, VisionPose

LATENCY_MS = 41.0
LATENCY_NS = 41_000_000


def _link() -> VisionLink:
    return VisionLink(lockstep=True, n_frames=3, latency_ms=LATENCY_MS, timeout_s=5.0)


def test_a_request_for_new_frames_waits_for_three_frame_periods_and_the_latency():
    link = _link()
    link.requested(10_000_000_000)
    assert link.deadline_ns == 10_000_000_000 + 3 * FRAME_PERIOD_NS + STEP_NS + LATENCY_NS


def test_frames_already_taken_leave_only_the_latency_and_the_frames_still_to_come():
    link = _link()
    t = 10_000_000_000
    link.requested(t, frames_from_ns=t - 3 * FRAME_PERIOD_NS - STEP_NS)  # all three frames are in
    assert link.deadline_ns == t + LATENCY_NS
    link.requested(t, frames_from_ns=t - FRAME_PERIOD_NS)  # one is in, two more to come
    assert link.deadline_ns == t + 2 * FRAME_PERIOD_NS + STEP_NS + LATENCY_NS
    link.requested(t, frames_from_ns=t + 5 * FRAME_PERIOD_NS)  # never later than the request itself
    assert link.deadline_ns == t + 3 * FRAME_PERIOD_NS + STEP_NS + LATENCY_NS


def test_the_reply_takes_effect_at_the_deadline_and_answers_only_its_request():
    link = _link()
    t = 10_000_000_000
    link.requested(t, frames_from_ns=t - 3 * FRAME_PERIOD_NS - STEP_NS)
    assert not link.deliver(VisionPose("pose", t - 1, t), t + 1)  # an older request's reply
    assert link.deliver(VisionPose("pose", t, t - STEP_NS, X_WG=np.eye(4)), t + 1)
    assert link.take(t + LATENCY_NS - 1) is None
    assert link.take(t + LATENCY_NS).status == "pose"


def test_a_request_out_names_the_first_frame_it_allows():
    assert VisionRequestOut("outer", 7).frames_from_ns == 7
    assert VisionRequestOut("outer", 7, min_frame_stamp_ns=3).frames_from_ns == 3
