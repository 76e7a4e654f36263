"""Deterministic integration test: the recorded sensor traffic of one transfer motion, replayed into
the estimation code (the controller's FrameAssembler and the known-part program's per-cycle
TransferEstimation), gives the recorded estimates, SKLD, switch cycle and grasp pose bit for bit.

The fixture (tests/fixtures/known_part_transfer.mcap) is made by ``.venv/bin/python -m
tests.known_part.fixture``; regenerate it when a change is meant to change the estimates.
"""
import numpy as np
import pytest

from .fixture import PATH, X_GO_of, grasp_pose_msg, load, replay

pytestmark = pytest.mark.skipif(not PATH.exists(), reason="fixture missing: python -m tests.known_part.fixture")


@pytest.fixture(scope="module")
def recorded():
    return load()


@pytest.fixture(scope="module")
def replayed(recorded):
    return replay(recorded)


def test_fixture_is_one_transfer_with_its_switch(recorded):
    assert {"approach:start", "rest:start", "transfer:start", "switch:instant"} <= set(recorded.marks)
    m = recorded.marks
    assert m["approach:start"] < m["rest:start"] < m["transfer:start"] < m["switch:instant"]
    # the approach (the gripper calibration's ~1.5 s of frames) and the transfer to the switch
    assert PATH.stat().st_size < 700_000


def test_replay_switches_in_the_recorded_cycle(recorded, replayed):
    _, switch = replayed
    assert switch == recorded.marks["switch:instant"]


def test_replay_gives_the_recorded_estimates_bit_for_bit(recorded, replayed):
    results, _ = replayed
    published = {k: r.inertial for k, r in results.items() if r.inertial is not None}
    assert sorted(published) == sorted(recorded.estimates)
    with_cov = 0
    for step, msg in recorded.estimates.items():
        e = published[step]
        assert np.array_equal(np.array(msg.phi), e.phi)
        assert np.array_equal(np.array(msg.features), e.features, equal_nan=True)
        assert msg.skld == e.skld
        assert msg.samples == e.samples
        if len(msg.covariance):
            with_cov += 1
            assert np.array_equal(np.array(msg.covariance), e.covariance.ravel())
            assert np.array_equal(np.array(msg.feature_covariance), e.feature_covariance.ravel(), equal_nan=True)
    assert with_cov >= 5


def test_replay_gives_the_recorded_grasp_pose(recorded, replayed):
    results, switch = replayed
    choice = results[switch].choice
    assert choice.out.chosen == recorded.grasp_pose.chosen
    assert [h.label for h in choice.out.hypotheses] == [h.label for h in recorded.grasp_pose.hypotheses]
    # the pose travels as a quaternion: compare the messages the replay and the recording publish
    msg = grasp_pose_msg(choice.out, recorded.grasp_pose.header.stamp_ns, switch)
    assert msg.SerializeToString() == recorded.grasp_pose.SerializeToString()
    assert np.allclose(choice.X_GO, X_GO_of(recorded.grasp_pose), atol=1e-12)
