"""`binpick rejects` on the hard-frame fixture (a recording of depth frames, requests and vision's
results): the tally counts every result and every hypothesis of the results without a pose, and
the drawing is of the frame the result names."""
from __future__ import annotations

from pathlib import Path

from binpick.msgs.v1 import vision_pb2
from binpick.viz.rejects import depth_frame_mm, main, pose_results, reason_kind, tally

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "vision_hard_frames.mcap"


def test_reason_kinds_group_reasons_that_differ_only_in_their_numbers():
    assert reason_kind("approach depth -8.0 mm <= epsilon_p") == reason_kind("approach depth 2 mm <= epsilon_p")
    assert reason_kind("approach depth -8.0 mm <= epsilon_p") == "approach depth N mm <= epsilon_p"
    assert reason_kind("part wider than the open jaws") == "part wider than the open jaws"
    assert reason_kind("") == "valid"


def test_tally_counts_every_result_and_every_hypothesis_of_those_without_a_pose():
    results = pose_results(FIXTURE)
    no_pose = [r for r in results if r.status == vision_pb2.GripperPoseResult.NO_VALID_POSE]
    assert len(results) == 4 and len(no_pose) == 2  # the fixture's two late-pile poses and two no-pose frames
    t = tally(results)
    assert t.results == 4
    assert t.by_status == {"pose": 2, "no valid pose": 2}
    assert sum(t.no_pose_reasons.values()) == sum(len(r.hypotheses) for r in no_pose) > 0
    assert "valid" not in t.no_pose_reasons  # no hypothesis of a result without a pose passed
    assert t.lines()[0] == "4 pose results: 2 pose, 2 no valid pose"


def test_the_frame_drawn_is_the_newest_one_the_result_used():
    result = pose_results(FIXTURE)[1]
    depth = depth_frame_mm(FIXTURE, result.header.stamp_ns)
    assert depth is not None and depth.shape == (480, 640) and depth.max() > 0
    assert depth_frame_mm(FIXTURE, result.header.stamp_ns + 1) is None


def test_command_prints_the_tally_and_draws_the_last_result_without_a_pose(tmp_path, capsys):
    out = tmp_path / "rejects.png"
    assert main([str(FIXTURE), "--plot", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("4 pose results") and "rejected because:" in printed
    assert "the result at 73.236 s" in printed
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_says_what_is_missing(tmp_path, capsys):
    assert main([str(tmp_path / "none.mcap")]) == 1
    assert "no such file" in capsys.readouterr().err
    assert main([str(FIXTURE), "--plot", str(tmp_path / "x.png"), "--result", "5"]) == 1
    assert "there are 2 to choose from" in capsys.readouterr().err
