"""The JR3 reports +V(a, g, w, alpha) phi of its load (gripper included), in S, plus bias, drift, noise.

Predictions use MuJoCo's own accelerations at the sensor site and the true inertial parameters of
the load; MuJoCo's own force/torque sensors at the site are the cross-check.
"""

import numpy as np
import pytest

from binpick.cell.parts import load_part
from binpick.dynamics.load_model import data_matrix
from sim.commands import Command, JointCommand
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.parts import catalogue as cat
from sim.scenes import excite, held_part_emulator

CFG = EmulatorConfig(depth=False, seed=5)
SIG = np.array([CFG.jr3.force_sigma_n] * 3 + [CFG.jr3.torque_sigma_nm] * 3)


def _pred(o, with_part: bool) -> np.ndarray:
    tr = o.truth
    V = data_matrix(tr.a_S, tr.g_S, tr.w_S, tr.alpha_S)
    phi = tr.phi_gripper_S + (tr.phi_S if with_part else 0.0)
    return V @ phi


def _jr3_minus_offsets(e, o) -> np.ndarray:
    return np.concatenate([o.jr3_force_n, o.jr3_torque_nm]) - o.truth.jr3_offset


def _run(e, outs, with_part):
    pred, mj, jr = [], [], []
    for o in outs:
        pred.append(_pred(o, with_part))
        mj.append(o.truth.wrench_mj)
        jr.append(_jr3_minus_offsets(e, o))
    return np.array(pred), np.array(mj), np.array(jr)


def test_static_gripper_reports_plus_V_phi():
    e = CellEmulator(CFG)
    q = e.last_output.robot.setpoint_rad
    outs = [e.step(Command(JointCommand(e.step_index, q))) for _ in range(200)][100:]
    pred, mj, jr = _run(e, outs, with_part=False)
    # At rest the sensor holds the gripper up: f = -m g_S, so f . g_S < 0 and |f| = m |g|.
    m = outs[-1].truth.phi_gripper_S[0]
    f = mj[-1, :3]
    assert np.dot(f, outs[-1].truth.g_S) < 0.0
    assert abs(np.linalg.norm(f) - m * 9.81) < 0.02
    np.testing.assert_allclose(mj, pred, atol=2e-3)
    assert np.all(np.abs(jr - pred) < 5.0 * SIG)


def test_moving_gripper_reports_plus_V_phi():
    e = CellEmulator(CFG)
    outs = excite(e, 0.8)
    pred, mj, jr = _run(e, outs, with_part=False)
    dyn = np.abs(pred - pred[0]).max(axis=0)
    assert dyn[:3].max() > 2.0  # the motion is felt (N)
    # Only the jaws, pressed open against their end stops, move relative to S (a few 10 mN).
    np.testing.assert_allclose(mj, pred, atol=0.05)
    res = jr - mj
    assert np.all(np.abs(res.mean(axis=0)) < 4.0 * SIG / np.sqrt(len(res)))
    np.testing.assert_allclose(res.std(axis=0), SIG, rtol=0.2)


def test_static_arm_with_piston_rod_in_inner_grasp():
    cad = load_part("piston_rod")
    X_GO = np.eye(4)
    X_GO[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    X_GO[2, 3] = -0.012
    gap = 2.0 * (np.sqrt(0.023**2 - 0.008**2) - 0.008)
    e = held_part_emulator(cat.piston_rod("rod", cad), X_GO, gap, True, CFG, settle_s=0.3)
    q = e.last_output.robot.setpoint_rad
    outs = [e.step(Command(JointCommand(e.step_index, q))) for _ in range(100)]
    pred, mj, jr = _run(e, outs, with_part=True)
    # The rod adds its weight and the torque of its offset centre of mass (0.79 kg, 42 mm).
    assert abs(np.linalg.norm(mj[-1, :3]) - (outs[-1].truth.phi_gripper_S[0] + cad.mass_kg) * 9.81) < 0.05
    assert np.linalg.norm(mj[-1, 3:]) > 0.25
    np.testing.assert_allclose(mj, pred, atol=5e-3)
    assert np.all(np.abs(jr - pred) < 5.0 * SIG + 5e-3)


def test_moving_arm_with_piston_rod_in_inner_grasp():
    cad = load_part("piston_rod")
    X_GO = np.eye(4)
    X_GO[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    X_GO[2, 3] = -0.012
    gap = 2.0 * (np.sqrt(0.023**2 - 0.008**2) - 0.008)
    e = held_part_emulator(cat.piston_rod("rod", cad), X_GO, gap, True, CFG)
    outs = excite(e, 1.0)
    assert all(o.truth.grasped == "rod" for o in outs)
    # The part's true phi in S equals its CAD data moved by the true grasp pose (within the instance).
    pred, mj, jr = _run(e, outs, with_part=True)
    span = pred.max(axis=0) - pred.min(axis=0)
    assert span[0] > 20.0 and span[4] > 1.0
    # The held part is not welded: contact compliance and the jaws' own dynamics leave a residual
    # of well under a percent of the dynamic wrench.
    rms = np.sqrt(((mj - pred) ** 2).mean(axis=0))
    assert np.all(rms[:3] < 0.15) and np.all(rms[3:] < 0.015), rms
    assert np.all(rms < 0.01 * span + 3 * SIG), (rms, span)
    res = jr - mj
    np.testing.assert_allclose(res.std(axis=0), SIG, rtol=0.2)


def test_bias_and_drift_are_seeded_and_sized():
    a, b = CellEmulator(CFG), CellEmulator(EmulatorConfig(depth=False, seed=6))
    assert not np.allclose(a.jr3.bias_wrench, b.jr3.bias_wrench)
    np.testing.assert_array_equal(a.jr3.bias_wrench, CellEmulator(CFG).jr3.bias_wrench)
    assert np.all(np.abs(a.jr3.bias_wrench[:3]) < 5 * CFG.jr3.force_bias_sigma_n)


def test_adis_reads_angular_rate_in_its_frame():
    e = CellEmulator(CFG)
    outs = excite(e, 0.5)
    R_SI = e.truth_cell.X_SI[:3, :3]
    res = np.array([o.imu_gyro_radps - e.adis.bias_gyro - R_SI.T @ o.truth.w_S for o in outs])
    assert np.abs(np.array([o.truth.w_S for o in outs])).max() > 1.0
    np.testing.assert_allclose(res.std(axis=0), CFG.adis.gyro_sigma_radps, rtol=0.25)
    assert np.all(np.abs(res.mean(axis=0)) < 4 * CFG.adis.gyro_sigma_radps / np.sqrt(len(res)))


@pytest.mark.parametrize("gap", [0.01, 0.06])
def test_nominal_gripper_phi_equals_truth_without_calibration_error(gap):
    from dataclasses import replace

    e = CellEmulator(replace(CFG, perfect_calibration=True), initial_gap_m=gap, gripper_closed=False)
    phi_true = e.last_output.truth.phi_gripper_S
    phi_nom = e.cell.phi_gripper_S(e.last_output.gripper.width_m)
    np.testing.assert_allclose(phi_true, phi_nom, atol=1e-9)
    e2 = CellEmulator(CFG, initial_gap_m=gap)
    d = np.abs(e2.last_output.truth.phi_gripper_S - e2.cell.phi_gripper_S(e2.last_output.gripper.width_m))
    assert d[0] > 1e-4  # a calibration-sized mass error (kg)
