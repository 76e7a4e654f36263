"""Algorithm 1 on recorded hard frames (tests/fixtures/vision_hard_frames.mcap: requests of a lockstep
run answered late in a pile or with no pose, made by tests/fixtures/make_vision_hard_frames.py) gives
the results recorded with them, apart from the timings (every decision exactly, every number to
``RESULT_RTOL``: the last bits depend on the CPU's SIMD kernels): the pipeline's decisions on the
frames where it is hardest stay what they were when the fixture was made."""
from __future__ import annotations

from pathlib import Path

import pytest

from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from binpick.msgs.v1 import vision_pb2
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.params import service_params
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.engine import PoseReply, PoseRequest
from services.vision.messages import result_msg
from services.vision.recorded import recorded_requests, result_differences

RECORDED = recorded_requests(Path(__file__).resolve().parents[1] / "fixtures" / "vision_hard_frames.mcap")


def test_the_fixture_holds_late_and_no_pose_requests():
    labels = [r.label for r in RECORDED]
    assert "no pose" in labels and "late in the pile" in labels
    for r in RECORDED:
        assert len(r.frames) == r.request.n_frames == 3
        assert (r.result.status == vision_pb2.GripperPoseResult.POSE) == (r.label == "late in the pile")


@pytest.mark.parametrize("i", range(len(RECORDED)), ids=[f"{r.label} seed {r.seed}" for r in RECORDED])
def test_recorded_frames_give_the_recorded_results(i):
    rec = RECORDED[i]
    est = GripperPoseEstimator(CellModel.from_description(load_cell()), load_gripper(), service_params(rec.grasp, rec.seed))
    result = est.compute([f.depth_mm for f in rec.frames], rec.exclude_p_W, rec.exclude_radius_m)
    request = PoseRequest(rec.request.header.stamp_ns, rec.grasp, rec.request.n_frames, rec.request.min_frame_stamp_ns,
                          rec.exclude_p_W, rec.exclude_radius_m)
    assert result_differences(result_msg(PoseReply(request, result, rec.frames)), rec.result) == []
