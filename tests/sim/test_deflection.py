"""Joint stiffness in the emulator: the nominal arm parameter times a seeded calibration error, and a
pose commanded through the controller's deflection-compensating IK lands where it was asked to."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.robot import RX60
from services.estimation.arm import ArmModel
from sim.calibration import perturb_cell
from sim.commands import Command, JointCommand
from sim.config import CalibrationError, EmulatorConfig
from sim.emulator import CellEmulator

CELL = load_cell()
K_NOMINAL = np.array(RX60.joint_stiffness_nm_per_rad)


def test_stiffness_error_is_seeded_and_calibration_sized():
    assert np.array_equal(perturb_cell(CELL, CalibrationError(), None).joint_stiffness_scale, np.ones(6))
    draws = np.array([perturb_cell(CELL, CalibrationError(), np.random.default_rng([s, 1])).joint_stiffness_scale
                      for s in range(300)])
    assert 0.045 < (draws - 1.0).std() < 0.055 and abs((draws - 1.0).mean()) < 0.01
    again = perturb_cell(CELL, CalibrationError(), np.random.default_rng([5, 1])).joint_stiffness_scale
    np.testing.assert_array_equal(again, draws[5])
    zero = perturb_cell(CELL, CalibrationError(joint_stiffness_rel=0.0), np.random.default_rng([5, 1]))
    np.testing.assert_array_equal(zero.joint_stiffness_scale, np.ones(6))


def test_emulator_stiffness_is_nominal_times_truth_and_damping_follows_it():
    emu = CellEmulator(EmulatorConfig(depth=False, seed=3), depth="off")
    m = emu.model
    k = m.jnt_stiffness[emu.flex_jid]
    np.testing.assert_allclose(k, K_NOMINAL * emu.truth_cell.joint_stiffness_scale, rtol=1e-15)
    assert np.abs(k / K_NOMINAL - 1.0).max() > 1e-3  # the truth is not the nominal
    # damping ratio joint_damping_ratio of each locked-rotor mode at q_home, from the true k
    d = mujoco.MjData(m)
    d.qpos[emu.qadr] = RX60.q_home_rad
    d.qpos[emu.jaw_qadr] = emu.jaw_stroke_m
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    I_link = M[emu.flex_dadr, emu.flex_dadr]
    zeta = m.dof_damping[emu.flex_dadr] / (2.0 * np.sqrt(k * I_link))
    np.testing.assert_allclose(zeta, emu.config.physics.joint_damping_ratio, rtol=1e-12)
    modes_hz = np.sqrt(k / I_link) / (2 * np.pi)
    assert np.all((modes_hz > 8.0) & (modes_hz < 25.0))
    emu.close()


def _grasp_pose(x: float, y: float, z: float) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = (x, y, z)
    return X


# The stiffness error alone (and the gripper's): the geometry and masses a calibrated cell still gets
# wrong move the TCP by a millimetre or so on their own (tests/sim/test_perturbation.py).
STIFFNESS_ERROR_ONLY = replace(CalibrationError(), link_offset_m=(0.0, 0.0), joint_zero_deg=(0.0, 0.0),
                               link_mass_rel=(0.0, 0.0), link_com_rel=(0.0, 0.0), tool_position_m=(0.0, 0.0),
                               base_position_m=(0.0, 0.0), base_rotation_deg=(0.0, 0.0))


def _land(arm: ArmModel, X_WG: np.ndarray, seed: int) -> np.ndarray:
    """Drive the emulator from q_home to ik_gripper(X_WG) on a smooth 1.2 s joint path, hold 0.4 s, and
    return the true TCP position error (3,), mm."""
    emu = CellEmulator(EmulatorConfig(depth=False, seed=seed, calibration=STIFFNESS_ERROR_ONLY), depth="off")
    q0 = np.array(RX60.q_home_rad)
    q1 = arm.ik_gripper(X_WG, q0)
    n_move, n_hold, dt = 600, 200, emu.cycle_s
    for n in range(n_move + n_hold):
        s = min((n + 1) / n_move, 1.0)
        blend = 0.5 - 0.5 * np.cos(np.pi * s)
        rate = 0.5 * np.pi * np.sin(np.pi * s) / (n_move * dt) if s < 1.0 else 0.0
        out = emu.step(Command(JointCommand(emu.step_index, q0 + blend * (q1 - q0), rate * (q1 - q0))))
    assert out.robot.fault.code.name == "NONE" and emu.n_refused == 0
    assert emu.data.ncon == 0  # nothing touched: the structure alone decides where the TCP is
    err_mm = 1e3 * (out.truth.X_WG[:3, 3] - X_WG[:3, 3])
    emu.close()
    return err_mm


# targets over the bin, the gripper clear of its walls (a housing on a wall is held off the pose)
@pytest.mark.parametrize("target, seed", [((0.36, 0.0, 0.12), 0), ((0.42, -0.08, 0.22), 1)])
def test_a_commanded_pose_lands_within_half_a_millimetre(target, seed):
    X = _grasp_pose(*target)
    err_rigid = _land(ArmModel(CELL, compensate_deflection=False), X, seed)
    err = _land(ArmModel(CELL), X, seed)
    # without the compensation the arm sags by millimetres, mostly back towards the base and down
    assert np.linalg.norm(err_rigid[:2]) > 2.0 and err_rigid[2] < -1.5
    assert np.linalg.norm(err) < 0.5
