"""The vision service's logic apart from transport: a ring of recent depth frames, requests that
wait for n fresh frames, and Algorithm 1 on them. The service feeds it messages; the in-process
cell and the tests feed it arrays."""
from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.cell.gripper import GripperGeometry
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import service_params
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import VisionResult


# requests from clients without a sender id that may wait at once (see VisionEngine.submit)
MAX_ANONYMOUS_PENDING = 4


@dataclass(frozen=True)
class DepthSample:
    seq: int
    stamp_ns: int
    depth_mm: np.ndarray


@dataclass
class PoseRequest:
    stamp_ns: int              # sim time of the request; the reply carries it back
    grasp: GraspType
    n_frames: int
    min_frame_stamp_ns: int
    exclude_p_W: np.ndarray | None = None  # (K, 3) failed grasps: no pose near them
    exclude_radius_m: float = 0.0
    sender: int | None = None  # who asked (the publisher's id; None: a client without one)


@dataclass
class PoseReply:
    request: PoseRequest
    result: VisionResult
    frames: list[DepthSample] = field(default_factory=list)


class VisionEngine:
    def __init__(self, cell: CellDescription, gripper: GripperGeometry, n_frames: int = 3, buffer_frames: int = 12, seed: int = 0):
        model = CellModel.from_description(cell)  # the nominal cell: what the services are told
        self.estimators = {g: GripperPoseEstimator(model, gripper, service_params(g, seed)) for g in GraspType}
        self.n_frames = n_frames
        self.frames: deque[DepthSample] = deque(maxlen=buffer_frames)
        self.pending: list[PoseRequest] = []

    def add_frame(self, sample: DepthSample) -> None:
        self.frames.append(sample)

    def restart(self, stamp_ns: int, request_margin_ns: int = 5_000_000_000) -> int:
        """The camera started over at ``stamp_ns`` (a new pile, a new clock): forget its frames, and
        the requests stamped more than ``request_margin_ns`` after it (asked on the old clock, they
        would wait for ever). Returns how many requests were dropped."""
        self.frames.clear()
        kept = [r for r in self.pending if r.stamp_ns <= stamp_ns + request_margin_ns]
        dropped = len(self.pending) - len(kept)
        self.pending = kept
        return dropped

    def submit(self, request: PoseRequest) -> bool:
        """Queue ``request``. A sender waits on one request at a time (the controller's VisionLink
        keeps one outstanding): a newer one from the same sender replaces the one still pending, so
        a client that floods requests costs one pose at a time, not a queue of them. Requests of
        clients without a sender id (a replay, a bare Zenoh put) cannot be told apart: at most
        ``MAX_ANONYMOUS_PENDING`` of them wait, the oldest is dropped. Returns True if one was dropped."""
        if request.n_frames <= 0:
            request.n_frames = self.n_frames
        if request.sender:
            kept = [r for r in self.pending if r.sender != request.sender]
        else:
            anonymous = [r for r in self.pending if not r.sender]
            oldest = anonymous[0] if len(anonymous) >= MAX_ANONYMOUS_PENDING else None
            kept = [r for r in self.pending if r is not oldest]
        dropped = len(kept) < len(self.pending)
        kept.append(request)
        self.pending = kept
        return dropped

    def ready(self) -> list[PoseReply]:
        """Compute every pending request whose n frames (the first n at or after its minimum stamp) are in."""
        return list(self.ready_iter())

    def ready_iter(self) -> Iterator[PoseReply]:
        """:meth:`ready`, one reply at a time as each is computed (its caller can publish it at
        once); requests of known senders (the controller) before those of clients without an id."""
        left = sorted(self.pending, key=lambda r: not r.sender)  # stable: arrival order within each
        waiting: list[PoseRequest] = []
        try:
            while left:
                req = left.pop(0)
                fresh = [f for f in self.frames if f.stamp_ns >= req.min_frame_stamp_ns][: req.n_frames]
                if len(fresh) < req.n_frames:
                    waiting.append(req)
                    continue
                result = self.estimators[req.grasp].compute([f.depth_mm for f in fresh], req.exclude_p_W, req.exclude_radius_m)
                yield PoseReply(req, result, fresh)
        finally:
            self.pending = waiting + left  # a caller that stops early leaves the rest pending
