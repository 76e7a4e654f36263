"""The held load from a static wrench with the wrist tilted: the gripper's tare carried to the
present orientation, the centre of mass at the height of a square hold (known answers)."""
import numpy as np

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import phi_from_body, wrench
from binpick.geometry.transforms import rot_x, rot_y, rot_z
from services.estimation.known_part.static_load import com_G_at_height, gravity_S, tare_now

CELL = load_cell()
ZERO = np.zeros(3)


def _static(phi_S, R_WS):
    return wrench(phi_S, ZERO, gravity_S(R_WS), ZERO, ZERO)


def test_the_tare_follows_the_wrist_turned_about_a_tilted_axis():
    phi_g = CELL.phi_gripper_S(CELL.gripper.geometry.gap_min_m)
    offset = np.array([0.3, -0.2, 1.1, 0.01, -0.02, 0.005])  # the JR3's own offset
    R_tare = rot_x(np.deg2rad(180.0 - 15.0))  # z_S 15 deg off straight down
    R_now = R_tare @ rot_z(np.deg2rad(60.0))  # a regrasp's turn about z_S
    w_tare = _static(phi_g, R_tare) + offset
    w_now = _static(phi_g, R_now) + offset
    np.testing.assert_allclose(tare_now(w_tare, phi_g, R_tare, R_now), w_now, atol=1e-12)
    # without the carry the tare would be off by about a newton
    assert np.linalg.norm((w_now - w_tare)[:3]) > 1.0


def test_the_centre_of_mass_of_a_square_hold_with_the_wrist_tilted():
    X_SG = CELL.X_SG
    c_G = np.array([0.042 * np.cos(0.7), 0.042 * np.sin(0.7), -0.003])  # a rod's COM, a square hold
    c_S = X_SG[:3, :3] @ c_G + X_SG[:3, 3]
    phi = phi_from_body(0.79, c_S, np.diag([2.5e-4, 2.7e-3, 2.9e-3]), np.eye(3))
    for tilt_deg, about in ((0.0, rot_x), (15.0, rot_x), (20.0, rot_y)):
        R_WS = rot_x(np.pi) @ about(np.deg2rad(tilt_deg))
        got = com_G_at_height(_static(phi, R_WS), X_SG, c_G[2])
        np.testing.assert_allclose(got, c_G, atol=1e-9)
    # the across-the-force part alone (as before) turns its direction about z_G by tens of degrees
    R_WS = rot_x(np.pi) @ rot_x(np.deg2rad(15.0))
    w = _static(phi, R_WS)
    f, tau = w[:3], w[3:]
    c_perp_G = X_SG[:3, :3].T @ (np.cross(f, tau) / (f @ f))
    assert abs(np.rad2deg(np.arctan2(c_perp_G[1], c_perp_G[0]) - 0.7)) > 20.0
