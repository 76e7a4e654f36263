"""The switch happens in the cycle the stop rule fires; the information-form IV is the exact batch IV."""
import numpy as np

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import data_matrix
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.known_part.batch_iv import InformationFormIV
from services.estimation.known_part.excitation_choice import make_excitation
from services.estimation.motion import JointMotion, MotionSample
from services.estimation.primitives import move_joints
from services.estimation.sensor_frame import SensorFrame
from sim.scenes import Q_PARK_RAD

FIRE_AT = 137


def _frame(step, q):
    z = np.zeros(3)
    return SensorFrame(step, step * 2_000_000, q, np.zeros(6), z, z, z, z, z, z, 0.03, False, True)


def test_switch_is_commanded_in_the_cycle_the_rule_fires():
    arm = ArmModel(load_cell())
    q0 = np.array(Q_PARK_RAD)
    qa, qb = q0 + np.array([-0.8, 0.1, 0.0, 0.0, 0.1, 0.5]), q0 + np.array([-0.3, 0.0, -0.1, 0.0, 0.0, -0.4])
    exc = make_excitation(0.1, 0.7, 0.4)
    calls = {"n": 0}
    log = {}

    def rule_fires():
        calls["n"] += 1
        return calls["n"] == FIRE_AT

    def program(ctl):
        yield from move_joints(ctl, qa, limits=ctl.limits.reduced(*exc.peaks()), superposition=exc, abort=rule_fires)
        log["state_at_switch"] = MotionSample(ctl.setpoint.position_rad.copy(), ctl.setpoint.velocity_rad_s.copy(),
                                              ctl.setpoint.acceleration_rad_s2.copy())
        log["switch_frame"] = ctl.frame.step
        yield from move_joints(ctl, qb)
        return "done"

    ctl = Controller(arm, ControllerConfig(), program)
    outs = [ctl.on_frame(_frame(k, q0)) for k in range(FIRE_AT + 3)]
    # abort() is asked after each cycle's yield, so the FIRE_AT-th call happens in the frame of step FIRE_AT.
    assert log["switch_frame"] == FIRE_AT
    # That frame's output is already the first cycle of the new time-optimal motion towards qb,
    # planned from the commanded state where the rule fired.
    ref = JointMotion(q0, ctl.limits, 0.002)
    ref.reset_state(log["state_at_switch"])
    ref.set_target(qb)
    expected = ref.step()
    np.testing.assert_allclose(outs[FIRE_AT].position_rad, expected.position_rad, rtol=0, atol=1e-12)
    # and the cycle before was still the superposed transfer towards qa (not the same command)
    assert np.linalg.norm(outs[FIRE_AT - 1].position_rad - log["state_at_switch"].position_rad) < 1e-12


def test_information_form_iv_recovers_phi_exactly_on_noise_free_data():
    rng = np.random.default_rng(3)
    phi = np.array([0.8, 0.03, -0.01, 0.09, 0.02, 0.001, -0.002, 0.018, 0.003, 0.004])
    b = rng.normal(0, 0.5, 6)
    est = InformationFormIV(16)
    for _ in range(200):
        a, g, w, al = (rng.normal(0, s, 3) for s in (2.0, 9.81, 1.0, 5.0))
        V = np.hstack([data_matrix(a, g, w, al), np.eye(6)])
        Z = V + rng.normal(0, 0.01, V.shape) * np.abs(V)  # instruments: correlated, not equal
        Z[:, 10:] = np.eye(6)
        est.update(V, Z, V @ np.r_[phi, b], np.eye(6))
    np.testing.assert_allclose(est.phi, np.r_[phi, b], rtol=1e-9, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(est.covariance) > 0)
