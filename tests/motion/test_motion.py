"""Ruckig joint motion and the superposed excitation stay within the arm's limits."""
import numpy as np
import pytest

from binpick.robot.parameters import RX60
from services.estimation.motion import JointLimits, JointMotion, MotionSample, SinusoidalExcitation, limit_violations

DT = 0.002


def run(motion: JointMotion, max_steps: int = 20000) -> np.ndarray:
    qs = [motion.current().position_rad]
    for _ in range(max_steps):
        qs.append(motion.step().position_rad)
        if motion.finished:
            break
    return np.array(qs)


def test_reaches_target_within_limits():
    limits = JointLimits.of(RX60, scale=0.5)
    q0 = np.array(RX60.q_home_rad)
    target = q0 + np.array([0.8, -0.3, 0.5, 1.0, -0.6, 2.0])
    motion = JointMotion(q0, limits, DT)
    motion.set_target(target)
    qs = run(motion)
    assert motion.finished
    np.testing.assert_allclose(qs[-1], target, atol=1e-9)
    assert limit_violations(qs, DT, limits, tolerance=1e-3) == []
    assert motion.duration_s == pytest.approx((len(qs) - 1) * DT, abs=DT)


def test_target_switch_takes_effect_in_the_same_cycle_and_stays_smooth():
    limits = JointLimits.of(RX60, scale=0.5)
    q0 = np.array(RX60.q_home_rad)
    motion = JointMotion(q0, limits, DT)
    motion.set_target(q0 + np.array([0.8, 0.5, -0.5, 0.8, -0.5, 0.8]))
    qs = [motion.current().position_rad]
    for _ in range(150):
        qs.append(motion.step().position_rad)
    before = motion.current()
    new_target = q0 + np.array([-0.3, -0.2, 0.3, -0.3, 0.3, -0.3])
    motion.set_target(new_target)
    after = motion.step()
    qs.append(after.position_rad)
    # the very next cycle already turns every joint's acceleration towards the new target
    towards = np.sign(new_target - before.position_rad)
    assert np.all(np.sign(after.acceleration_rad_s2 - before.acceleration_rad_s2) == towards)
    qs.extend(run(motion)[1:])
    qs = np.array(qs)
    np.testing.assert_allclose(qs[-1], new_target, atol=1e-9)
    assert limit_violations(qs, DT, limits, tolerance=1e-3) == []


def test_excitation_derivatives_match_finite_differences():
    exc = SinusoidalExcitation.default(amplitude_rad=0.05)
    T = 2.0
    h = 1e-5
    for t in (0.01, 0.13, 0.4, 1.0, 1.8, 1.99):
        q, v, a, j = exc.sample(t, duration_s=T)
        qp, vp, ap, _ = exc.sample(t + h, duration_s=T)
        qm, vm, am, _ = exc.sample(t - h, duration_s=T)
        np.testing.assert_allclose((qp - qm) / (2 * h), v, atol=1e-5)
        np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-4)
        np.testing.assert_allclose((ap - am) / (2 * h), j, rtol=1e-5, atol=1e-2)
    for t in (0.0, T):
        for x in exc.sample(t, duration_s=T):
            np.testing.assert_allclose(x, 0.0, atol=1e-12)


def test_superposed_transfer_stays_within_full_limits_and_switches_cleanly():
    full = JointLimits.of(RX60, scale=0.8)
    exc = SinusoidalExcitation.default(amplitude_rad=0.04, base_frequency_hz=1.0)
    v, a, j = exc.peaks()
    base_limits = full.reduced(v, a, j)
    q0 = np.array(RX60.q_home_rad)
    motion = JointMotion(q0, base_limits, DT)
    motion.set_target(q0 + np.array([1.2, 0.3, -0.4, 0.2, 0.3, -0.5]))
    qs = [q0]
    t = 0.0
    for k in range(400):
        base = motion.step()
        t = (k + 1) * DT
        off = exc.sample(t, duration_s=motion.duration_s)
        qs.append(base.position_rad + off[0])
    # the stop rule fires: continue from the commanded state with full limits to a place target
    base = motion.current()
    off = exc.sample(t, duration_s=motion.duration_s)
    motion.reset_state(MotionSample(base.position_rad + off[0], base.velocity_rad_s + off[1], base.acceleration_rad_s2 + off[2]))
    motion.set_limits(full)
    motion.set_target(q0 + np.array([1.0, 0.2, -0.3, 0.0, 0.5, 0.0]))
    qs.extend(run(motion)[1:])
    qs = np.array(qs)
    assert motion.finished
    assert limit_violations(qs, DT, full, tolerance=2e-3) == []
