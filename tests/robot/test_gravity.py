"""Gravity torques: an analytic pose, the potential energy's gradient, and MuJoCo's qfrc_bias at the
flex dofs of the emulator's flexible-joint arm (an independent implementation)."""

from dataclasses import replace

import mujoco
import numpy as np
from support.flange_load import flange_load_F
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.robot import RX60, gravity_torques, link_frames
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator

G_B = np.array([0.0, 0.0, -9.81])


def test_point_mass_on_flange_at_home_pose():
    # Links without mass, 2 kg at the flange origin. At q_home the forearm is horizontal along +x
    # and the flange points down 0.31 m in front of J2/J3: gravity pulls the mass down, which turns
    # J2 and J3 about +y by m g 0.31; J4 (axis along the forearm) and J5 (flange straight below it)
    # see nothing.
    arm = replace(RX60, links=())
    tau = gravity_torques(arm.q_home_rad, arm, np.array([2.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(tau, [0.0, 2.0 * 9.81 * 0.31, 2.0 * 9.81 * 0.31, 0.0, 0.0, 0.0], atol=1e-12)


def _potential_energy(q, phi_tool_F):
    """V(q) = -sum m g . c over the links and the tool, from the link frames alone."""
    frames = link_frames(q, RX60)
    V = 0.0
    for i, X in enumerate(frames):
        m, mc = RX60.links[i + 1].phi[0], RX60.links[i + 1].phi[1:4]
        if i == 5:
            m, mc = m + phi_tool_F[0], mc + phi_tool_F[1:4]
        V -= G_B @ (m * X[:3, 3] + X[:3, :3] @ mc)
    return V


@settings(max_examples=30, deadline=None)
@given(
    q=st.lists(st.floats(-2.5, 2.5), min_size=6, max_size=6),
    tool=st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
)
def test_torques_are_minus_the_gradient_of_the_potential_energy(q, tool):
    q = np.array(q)
    phi_tool_F = np.array([1.3, *tool])
    tau = gravity_torques(q, RX60, phi_tool_F)
    h = 1e-6
    grad = np.array([
        (_potential_energy(q + h * e, phi_tool_F) - _potential_energy(q - h * e, phi_tool_F)) / (2 * h)
        for e in np.eye(6)
    ])
    np.testing.assert_allclose(tau, -grad, atol=2e-7)


@pytest.fixture(scope="module")
def flex_model():
    """The emulator's flexible-joint arm at nominal truth, with the rotor stubs' 1 g masses removed."""
    emu = CellEmulator(EmulatorConfig(depth=False, perfect_calibration=True), depth="off")
    m = emu.model
    for b in range(m.nbody):
        if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "").startswith("rotor"):
            m.body_mass[b] = 0.0
    yield emu, m, mujoco.MjData(m)
    emu.close()


def test_torques_equal_mujoco_bias_at_the_flex_dofs(flex_model):
    emu, m, d = flex_model
    link6 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link6")
    tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "jr3_tool")
    rng = np.random.default_rng(7)
    mass0, ipos0 = m.body_mass[tool], m.body_ipos[tool].copy()
    for trial in range(40):
        # half the poses with a payload merged into the tool body (a held part), at any jaw gap
        if trial % 2:
            mp, cp = rng.uniform(0.1, 1.5), rng.uniform(-0.05, 0.05, 3) + [0.0, 0.0, 0.12]
            m.body_mass[tool] = mass0 + mp
            m.body_ipos[tool] = (mass0 * ipos0 + mp * cp) / (mass0 + mp)
        else:
            m.body_mass[tool], m.body_ipos[tool] = mass0, ipos0
        q = rng.uniform(RX60.lower, RX60.upper)
        d.qpos[:] = 0.0
        d.qpos[emu.qadr] = q
        d.qpos[emu.flex_qadr] = rng.normal(0.0, 0.01, 6)  # the link angles are motor + flex
        d.qpos[emu.jaw_qadr] = rng.uniform(0.0, emu.jaw_stroke_m, 2)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        tau = gravity_torques(q + d.qpos[emu.flex_qadr], RX60, flange_load_F(m, d, link6))
        np.testing.assert_allclose(tau, -d.qfrc_bias[emu.flex_dadr], atol=1e-10)
    m.body_mass[tool], m.body_ipos[tool] = mass0, ipos0
