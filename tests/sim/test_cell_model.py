"""The MJCF is built from the shared parameters: arm kinematics, part CAD data, calibration error,
structural flexibility."""

from dataclasses import replace

import mujoco
import numpy as np

from binpick.cell.cell import load_cell
from binpick.cell.parts import load_part
from binpick.dynamics.load_model import inertia_about_com
from binpick.robot.forward import forward_kinematics
from binpick.robot.parameters import RX60
from sim.calibration import perturb_cell
from sim.commands import Command, JointCommand
from sim.config import CalibrationError, EmulatorConfig, PhysicsConfig
from sim.emulator import CellEmulator
from sim.mjcf.builder import CellModelSpec, build_mjcf
from sim.parts import catalogue as cat

CFG = EmulatorConfig(depth=False, seed=8)


def test_rigid_arm_flange_matches_forward_kinematics():
    cell = load_cell()
    spec = CellModelSpec(cell, perturb_cell(cell, CalibrationError(), None), RX60,
                         PhysicsConfig(flexible_joints=False))
    xml, assets = build_mjcf(spec)
    m = mujoco.MjModel.from_xml_string(xml, assets)
    d = mujoco.MjData(m)
    link6 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link6")
    qadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i + 1}")] for i in range(6)]
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(RX60.lower, RX60.upper)
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        X_BF = forward_kinematics(q, RX60)
        X_WF = cell.X_WB @ X_BF
        np.testing.assert_allclose(d.xpos[link6], X_WF[:3, 3], atol=1e-12)
        np.testing.assert_allclose(d.xmat[link6].reshape(3, 3), X_WF[:3, :3], atol=1e-12)


def test_piston_rod_body_equals_its_cad_data():
    cad = load_part("piston_rod")
    cell = load_cell()
    part = cat.piston_rod("rod", cad)
    spec = CellModelSpec(cell, perturb_cell(cell, CalibrationError(), None), RX60, PhysicsConfig(),
                         (part,), with_arm=False)
    xml, assets = build_mjcf(spec)
    m = mujoco.MjModel.from_xml_string(xml, assets)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rod")
    assert abs(m.body_mass[b] - cad.mass_kg) < 1e-12
    np.testing.assert_allclose(m.body_ipos[b], cad.p_OC, atol=1e-12)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[b])
    R = R.reshape(3, 3)
    np.testing.assert_allclose(R @ np.diag(m.body_inertia[b]) @ R.T, cad.I_C_O, atol=1e-12)
    np.testing.assert_allclose(np.sort(m.body_inertia[b]), cad.principal_moments, rtol=1e-10)
    np.testing.assert_allclose(inertia_about_com(cad.phi_O()), cad.I_C_O, atol=1e-15)


def test_held_part_truth_phi_is_its_body_in_S():
    from binpick.dynamics.load_model import transform_phi
    from binpick.geometry.transforms import inv_X
    from sim.scenes import held_part_emulator

    cad = load_part("piston_rod")
    X_GO = np.eye(4)
    X_GO[2, 3] = -0.012
    gap = 2.0 * (np.sqrt(0.023**2 - 0.008**2) - 0.008)
    e = held_part_emulator(cat.piston_rod("rod", cad), X_GO, gap, True, CFG, settle_s=0.05)
    t = e.last_output.truth
    X_SO = inv_X(t.X_WS) @ t.X_WO["rod"]
    np.testing.assert_allclose(t.phi_S, transform_phi(cad.phi_O(), X_SO), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(inv_X(t.X_WG) @ t.X_WO["rod"], t.X_GO, atol=1e-12)
    # the rod's frame O is at its big-end bore; its centre of mass is 42 mm along x_O
    X_WO = t.X_WO["rod"]
    np.testing.assert_allclose(t.p_W_com["rod"], X_WO[:3, :3] @ cad.p_OC + X_WO[:3, 3], atol=1e-9)
    from sim.messages import truth_parts_msg
    from binpick.msgs.convert import vec3
    (msg_part,) = truth_parts_msg(e.last_output).parts
    np.testing.assert_allclose(vec3(msg_part.p_W_com), t.p_W_com["rod"], atol=1e-12)


def test_truth_differs_from_the_nominal_cell_by_a_calibration_sized_error():
    cell = load_cell()
    errs = []
    for seed in range(10):
        tc = CellEmulator(replace(CFG, seed=seed)).truth_cell
        errs.append(np.linalg.norm(tc.X_WC[:3, 3] - cell.X_WC[:3, 3]))
    assert 0.0005 < np.mean(errs) < 0.008
    exact = CellEmulator(replace(CFG, perfect_calibration=True)).truth_cell
    np.testing.assert_array_equal(exact.X_WC, cell.X_WC)


def _stop_after_motion(flexible: bool):
    e = CellEmulator(replace(CFG, physics=PhysicsConfig(flexible_joints=flexible)))
    q = e.last_output.robot.setpoint_rad.copy()
    v_peak, n_acc = 1.5, 150  # joint 5: accelerate for 0.3 s, then hold the setpoint
    defl = []
    for n in range(n_acc + 250):
        if n < n_acc:
            q[4] += v_peak * min(1.0, (n + 1) / 100.0) * e.cycle_s
        o = e.step(Command(JointCommand(e.step_index, q.copy())))
        defl.append(o.truth.q_link_rad[4] - o.robot.position_rad[4])
    return np.array(defl[n_acc:])


def test_structure_rings_after_a_stop_and_not_when_rigid():
    flex = _stop_after_motion(True)
    amp = flex - flex[-50:].mean()
    assert np.abs(amp[:50]).max() > 1e-3  # a visible oscillation (rad)
    assert np.abs(amp[-50:]).max() < 0.5 * np.abs(amp[:50]).max()  # damped
    crossings = np.nonzero(np.diff(np.sign(amp[:150])))[0]
    assert len(crossings) >= 4  # it oscillates, not just sags
    rigid = _stop_after_motion(False)
    assert np.abs(rigid).max() < 1e-4  # encoder quantisation only


def test_piston_rod_seats_on_the_feeder_in_its_defined_pose():
    from sim.scenes import Q_PARK_RAD, pose_change

    cell = load_cell()
    X = cell.feeder.X_WF.copy()
    X[2, 3] += 0.004  # let it drop 4 mm onto the pins' base
    e = CellEmulator(CFG, parts=(cat.piston_rod("rod").with_pose(X),), q_init_rad=np.array(Q_PARK_RAD))
    for _ in range(150):
        o = e.step(None)
    dp, da = pose_change(cell.feeder.X_WF, o.truth.X_WO["rod"])
    assert dp < 0.002 and da < 1.0, (dp, da)
