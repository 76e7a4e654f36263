"""Pose requests of a recording, each with the depth frames it was answered from and the result
recorded for it (recordings of cell keys ``sensors/kinect/depth``, ``vision/request``,
``vision/result``, e.g. tests/fixtures/vision_hard_frames.mcap)."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from google.protobuf.json_format import MessageToDict

from binpick import codec, keys
from binpick.msgs.convert import depth_mm
from binpick.msgs.v1 import vision_pb2
from services.recorder.mcap_reader import McapReader
from services.recorder.samples import iter_samples
from services.vision.algorithm.kernel import GraspType
from services.vision.engine import DepthSample

FRAME_SETS_METADATA = "frame_sets"  # metadata record: request stamp (ns) -> JSON of what the request was


@dataclass(frozen=True)
class RecordedRequest:
    """A pose request of a recording with the frames it was answered from and the result recorded."""

    label: str  # what the recording says of it (e.g. "no pose", "late in the pile")
    seed: int  # RANSAC seed of the engine that answered it
    grasp: GraspType
    frames: list[DepthSample]  # oldest first
    exclude_p_W: np.ndarray | None  # (K, 3) failed grasps
    exclude_radius_m: float
    request: vision_pb2.GripperPoseRequest
    result: vision_pb2.GripperPoseResult  # as recorded


def recorded_requests(path: str | Path) -> list[RecordedRequest]:
    """The requests answered in a recording, in the order of their results; label and seed come from
    its "frame_sets" metadata record (tests/fixtures/make_vision_hard_frames.py writes it)."""
    reader = McapReader(path)
    frames, requests, results = {}, {}, []
    for s in iter_samples(reader):
        if s.key.endswith("/" + keys.KINECT_DEPTH.suffix):
            img = codec.decode(keys.KINECT_DEPTH.msg_type, s.payload)
            depth = depth_mm(img)
            frames[codec.stamp_ns(img)] = DepthSample(0, codec.stamp_ns(img), depth)
        elif s.key.endswith("/" + keys.VISION_REQUEST.suffix):
            req = codec.decode(vision_pb2.GripperPoseRequest, s.payload)
            requests[req.header.stamp_ns] = req
        elif s.key.endswith("/" + keys.VISION_RESULT.suffix):
            results.append(codec.decode(vision_pb2.GripperPoseResult, s.payload))
    meta = reader.state.metadata.get(FRAME_SETS_METADATA, {})
    out = []
    for res in results:
        req = requests[res.request_stamp_ns]
        what = json.loads(meta.get(str(res.request_stamp_ns), "{}"))
        exclude = np.array([[p.x, p.y, p.z] for p in req.exclude_p_w]) if req.exclude_p_w else None
        out.append(RecordedRequest(what.get("label", ""), int(what.get("pile_seed", 0)),
                                   GraspType.INNER if req.grasp_type == vision_pb2.INNER else GraspType.OUTER,
                                   [replace(frames[t], seq=q) for t, q in zip(res.frame_stamps_ns, res.frame_seqs)], exclude,
                                   req.exclude_radius_m, req, res))
    return out


def result_without_timings(msg: vision_pb2.GripperPoseResult) -> vision_pb2.GripperPoseResult:
    """A copy of a result without what the wall clock measured (timings, the sequence number)."""
    copy = vision_pb2.GripperPoseResult()
    copy.CopyFrom(msg)
    copy.ClearField("timings")
    copy.header.seq = 0
    return copy


# Two runs of the same request agree on every decision (status, reasons, counts, which hypotheses)
# exactly and on every number to this relative tolerance: numpy and OpenCV pick their SIMD kernels
# by the CPU, so a host with AVX-512 rounds the last bits of a sum differently from the one the
# fixture was recorded on (seen: positions 0.5 um apart, 1e-9 of their value, every decision the
# same). A micrometre or a microradian is far below anything the cell resolves.
RESULT_RTOL = 1e-6
RESULT_ATOL = 1e-8


def result_differences(got: vision_pb2.GripperPoseResult, want: vision_pb2.GripperPoseResult,
                       rtol: float = RESULT_RTOL) -> list[str]:
    """Where two results disagree, timings aside: a path and both values per difference ([] when they agree)."""
    out: list[str] = []

    def walk(a, b, path: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{path}.{k}")
        elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b)):
                walk(x, y, f"{path}[{i}]")
        elif isinstance(a, float) or isinstance(b, float):
            x, y = float(a or 0.0), float(b or 0.0)
            if not math.isclose(x, y, rel_tol=rtol, abs_tol=RESULT_ATOL):
                out.append(f"{path}: {x!r} != {y!r}")
        elif a != b:
            out.append(f"{path}: {a!r} != {b!r}")

    walk(MessageToDict(result_without_timings(got), preserving_proto_field_name=True),
         MessageToDict(result_without_timings(want), preserving_proto_field_name=True), "result")
    return out
