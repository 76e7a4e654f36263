"""Deterministic integration test: the recorded sensor traffic of one transfer motion, replayed into
the estimation code (the controller's FrameAssembler and the known-part program's per-cycle
TransferEstimation), gives the recorded switch cycle and grasp pose exactly, and bit for bit the
same estimates when replayed twice on one machine. Against the fixture, which another CPU's BLAS
kernels recorded, the estimates agree to a tolerance: rounding differences of 1e-12 at the first
samples grow to 0.5% of phi (1% of the SKLD) while the regressors are ill-conditioned, early in the
transfer, and shrink to 1e-7 by the switch.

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


def close(a, b, rtol: float) -> bool:
    """Equal within ``rtol`` of the largest finite magnitude in ``a`` (NaN where ``a`` has NaN, the
    same infinity where it has one: an SKLD before the covariance is positive definite)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return False
    infinite = np.isinf(a) | np.isinf(b)
    if not np.array_equal(a[infinite], b[infinite]):
        return False
    finite = np.isfinite(a)
    scale = float(np.abs(a[finite]).max()) if finite.any() else 0.0
    return bool(np.all(np.abs(a[finite] - b[finite]) <= rtol * scale))


def test_close_tells_rounding_from_a_change():
    x = np.array([0.7950288385618092, 7.190063192932251e-04, 3.0e8])
    assert close(x, x * (1 + 1e-13), 1e-12)
    assert not close(x, x * (1 + 1e-6), 1e-7)
    assert not close(x, x[:2], 1.0)
    assert close([np.inf, 1.0], [np.inf, 1.0], 1e-12)
    assert not close([np.inf, 1.0], [1e300, 1.0], 1.0)


def test_replay_gives_the_recorded_estimates(recorded, replayed):
    results, switch = replayed
    published = {k: r.inertial for k, r in results.items() if r.inertial is not None}
    assert sorted(published) == sorted(recorded.estimates)
    with_cov = 0
    for step, msg in recorded.estimates.items():
        e = published[step]
        assert close(msg.phi, e.phi, 1e-2)
        assert close(msg.phi_raw, e.phi_raw, 1e-2)
        assert close(msg.features, e.features, 1e-2)
        assert close([msg.skld], [e.skld], 5e-2)
        assert msg.samples == e.samples
        if len(msg.covariance):
            with_cov += 1
            assert close(msg.covariance, e.covariance.ravel(), 1e-2)
    assert with_cov >= 5
    last = max(recorded.estimates)  # the estimate the switch used: rounding has died down
    assert close(recorded.estimates[last].phi, published[last].phi, 1e-5)


def test_replay_is_bit_for_bit_on_one_machine(recorded, replayed):
    again, switch = replay(recorded)
    first, first_switch = replayed
    assert switch == first_switch and sorted(again) == sorted(first)
    for step, r in first.items():
        if r.inertial is None:
            assert again[step].inertial is None
            continue
        e, f = r.inertial, again[step].inertial
        assert np.array_equal(e.phi, f.phi) and e.skld == f.skld
        assert np.array_equal(e.covariance, f.covariance)
        assert np.array_equal(e.features, f.features, equal_nan=True)


def test_replay_gives_the_recorded_grasp_pose(recorded, replayed):
    results, switch = replayed
    choice = results[switch].choice
    assert choice.out.chosen == recorded.grasp_pose.chosen
    assert [h.label for h in choice.out.hypotheses] == [h.label for h in recorded.grasp_pose.hypotheses]
    assert [h.reject_reason for h in choice.out.hypotheses] == [h.reject_reason for h in recorded.grasp_pose.hypotheses]
    assert np.allclose(choice.X_GO, X_GO_of(recorded.grasp_pose), atol=1e-9)
    # the pose travels as a quaternion: the message the replay publishes decodes to the recorded pose
    msg = grasp_pose_msg(choice.out, recorded.grasp_pose.header.stamp_ns, switch)
    assert np.allclose(X_GO_of(msg), X_GO_of(recorded.grasp_pose), atol=1e-9)
    assert close([h.score for h in msg.hypotheses], [h.score for h in recorded.grasp_pose.hypotheses], 1e-3)
