"""The controller's side of the vision service: one outstanding request, and the rule that says
when its reply takes effect (docs/design.md, "Time and determinism").

In lockstep a pose takes effect at a deadline fixed when it is requested: when its n frames are in
(an upper bound: n frame periods at 30 Hz and one control step from the first frame it may use, the
request's own sim time unless it allows earlier frames), or the request's time if that is later,
plus the configured vision latency. The loop blocks at that deadline until the reply is in,
so a run repeats exactly whatever the wall clock does. In real time a pose takes effect when it
arrives.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FRAME_PERIOD_NS = 33_333_334  # Kinect at 30 Hz
STEP_NS = 2_000_000


@dataclass
class VisionHypothesis:
    X_WG: np.ndarray | None          # valid hypotheses only
    approach_depth_m: float
    score: float
    valid: bool
    p_W: np.ndarray | None = None    # the surface point of the correlation maximum (rejected ones too)
    reason: str = ""                 # why it was rejected ("" when valid)
    to_support: bool = False         # the jaws go down until they touch the bin floor (a thin part)


@dataclass
class VisionPose:
    """A reply of the vision service, as the controller uses it."""

    status: str                      # "pose", "no valid pose", "bin empty", "invalid frame"
    request_stamp_ns: int
    newest_frame_stamp_ns: int
    X_WG: np.ndarray | None = None   # gripper pose at the top surface, approach along -z_W
    approach_depth_m: float = 0.0
    hypotheses: list[VisionHypothesis] = field(default_factory=list)
    to_support: bool = False         # the chosen pose's jaws go down until they touch the bin floor
    reason: str = ""
    compute_ms: float = 0.0


class VisionLink:
    def __init__(self, lockstep: bool, n_frames: int, latency_ms: float, timeout_s: float):
        self.lockstep = lockstep
        self.n_frames = n_frames
        self.latency_ns = int(round(latency_ms * 1e6))
        self.timeout_ns = int(round(timeout_s * 1e9))
        self.pending_stamp_ns: int | None = None
        self._pending_frames_from_ns = 0
        # the stamps of the requests of the current wait: a request asked again after a timeout
        # keeps its frames, so a late reply to an earlier one describes the scene as well
        self._answerable_ns: set[int] = set()
        self._reply: VisionPose | None = None
        self._effective_ns = 0
        self.replies_ignored = 0

    def requested(self, stamp_ns: int, frames_from_ns: int | None = None, again: bool = False) -> None:
        """A request at ``stamp_ns`` for frames from ``frames_from_ns`` on (default: its own time).
        ``again``: the outstanding request asked once more (after a timeout; real time), for the
        same frames: a reply to it or to any earlier request of this wait is taken."""
        if not again or self.pending_stamp_ns is None:
            self._answerable_ns = set()
        self._answerable_ns.add(stamp_ns)
        self.pending_stamp_ns = stamp_ns
        self._pending_frames_from_ns = stamp_ns if frames_from_ns is None else min(frames_from_ns, stamp_ns)
        self._reply = None

    @property
    def pending_frames_from_ns(self) -> int:
        return self._pending_frames_from_ns

    @property
    def deadline_ns(self) -> int | None:
        """Lockstep: the sim time by which the reply must be in (the loop blocks there until it is)."""
        if self.pending_stamp_ns is None or self._reply is not None:
            return None
        return self._deadline()

    def _deadline(self) -> int:
        frames_in_ns = self._pending_frames_from_ns + self.n_frames * FRAME_PERIOD_NS + STEP_NS
        return max(self.pending_stamp_ns, frames_in_ns) + self.latency_ns

    def deliver(self, reply: VisionPose, now_ns: int) -> bool:
        """Hand a reply to the link; False (and counted) if it answers no outstanding request."""
        if self.pending_stamp_ns is None or reply.request_stamp_ns not in self._answerable_ns or self._reply is not None:
            self.replies_ignored += 1
            return False
        self._reply = reply
        self._effective_ns = self._deadline() if self.lockstep else now_ns
        return True

    def take(self, now_ns: int) -> VisionPose | None:
        """The reply, once it has taken effect at ``now_ns``; clears the request."""
        if self._reply is None or now_ns < self._effective_ns:
            return None
        reply, self._reply, self.pending_stamp_ns = self._reply, None, None
        self._answerable_ns = set()
        return reply

    def timed_out(self, now_ns: int) -> bool:
        return (not self.lockstep and self.pending_stamp_ns is not None and self._reply is None
                and now_ns - self.pending_stamp_ns > self.timeout_ns)
