"""The online gripper calibration on rigid-body signals with known answers: the wrist load's mass and
first moments (a gripper differing from the nominal one), the accelerometers' biases, the JR3 offset;
and the constant wrench that accelerometer biases add."""
import numpy as np

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import data_matrix, transform_phi
from binpick.geometry.transforms import make_X, rot_z
from binpick.robot import RX60, tool_motion
from services.estimation.known_part.grasp_pose import known_part_description
from services.estimation.known_part.gripper_calibration import GripperCalibration, bias_wrench
from services.estimation.known_part.online_estimator import OnlineInertialEstimator
from services.estimation.sensor_frame import SensorFrame

CELL = load_cell()
GAP_CLOSED, GAP_HELD = 0.004, 0.0275
Q0 = np.array([-0.14, 0.37, 1.82, 0.0, 0.95, 3.0])
SF_BIAS = np.array([0.03, -0.05, 0.04])
ALPHA_BIAS = np.array([0.2, -0.1, 0.15])


def _frame(step, q, qd, qdd, phi_load, b, gap):
    m = tool_motion(q, qd, qdd, RX60, X_FT=CELL.X_FS)
    y = data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T) @ phi_load + b
    w_I = CELL.X_SI[:3, :3].T @ m.w_T
    return SensorFrame(step, step * 2_000_000, q, qd, y[:3], y[3:], m.a_T - m.g_T + SF_BIAS, m.alpha_T + ALPHA_BIAS,
                       w_I, np.zeros(3), gap, False, True)


def _motion(k, amp=np.array([0.3, 0.2, 0.2, 0.4, 0.3, 0.5]), om=np.array([2.0, 2.5, 3.0, 6.0, 7.0, 8.5])):
    """A smooth motion that starts at rest: q = Q0 + amp (1 - cos(om t))."""
    t = k * 0.002
    return Q0 + amp * (1 - np.cos(om * t)), amp * om * np.sin(om * t), amp * om**2 * np.cos(om * t)


def _true_gripper(gap):
    # the nominal gripper with 12 g more, its centre of mass moved by (1, -0.5, 1.5) mm
    phi = CELL.phi_gripper_S(gap).copy()
    dm, c = 0.012, np.array([0.001, -0.0005, 0.0015])
    phi[0] += dm
    phi[1:4] += phi[0] * c
    return phi


def test_bias_wrench_is_the_change_of_V_phi_under_accelerometer_biases():
    rng = np.random.default_rng(3)
    phi = transform_phi(known_part_description("piston_rod").phi_O, make_X(rot_z(0.4), np.array([0.01, 0.02, 0.1])))
    a, g, w, al = (rng.normal(size=3) for _ in range(4))
    dV = data_matrix(a + SF_BIAS, np.zeros(3), w, al + ALPHA_BIAS) - data_matrix(a, np.zeros(3), w, al)
    np.testing.assert_allclose(dV @ phi, bias_wrench(phi, SF_BIAS, ALPHA_BIAS), atol=1e-12)


def test_approach_recovers_the_gripper_the_biases_and_the_offset():
    b = np.array([0.8, -0.3, 0.5, 0.01, -0.02, 0.005])
    phi_true = _true_gripper(GAP_CLOSED)
    cal = GripperCalibration(CELL)
    z = np.zeros(6)
    cal.start(_frame(0, Q0, z, z, phi_true, b, GAP_CLOSED))
    for k in range(1, 1200):
        cal.update(_frame(k, *_motion(k), phi_true, b, GAP_CLOSED))
    r = cal.result()
    assert r is not None
    # mass and first moments from the data (the inertia leans on its nominal prior)
    np.testing.assert_allclose(r.phi[:4], phi_true[:4], rtol=0, atol=2e-5)
    np.testing.assert_allclose(r.sf_bias_S, SF_BIAS, atol=2e-3)
    np.testing.assert_allclose(r.alpha_bias_S, ALPHA_BIAS, atol=2e-2)
    np.testing.assert_allclose(r.offset[:3], b[:3], atol=2e-3)
    np.testing.assert_allclose(r.offset[3:], b[3:], atol=2e-4)


def test_calibrated_gripper_removes_its_error_from_the_object():
    """Eq. 4 with the calibrated gripper gives the object's mass and first moments where the nominal
    gripper leaves the calibration error in them."""
    part = known_part_description("piston_rod")
    phi_obj = transform_phi(part.phi_O, CELL.X_SG @ make_X(rot_z(0.7), np.array([0.0, 0.002, 0.007])))
    b = np.array([0.8, -0.3, 0.5, 0.01, -0.02, 0.005])
    z = np.zeros(6)
    cal = GripperCalibration(CELL)
    cal.start(_frame(0, Q0, z, z, _true_gripper(GAP_CLOSED), b, GAP_CLOSED))
    for k in range(1, 1200):
        cal.update(_frame(k, *_motion(k), _true_gripper(GAP_CLOSED), b, GAP_CLOSED))
    q_rest = _motion(1199)[0]
    results = {}
    for name, calibration in (("nominal", None), ("calibrated", cal.result())):
        est = OnlineInertialEstimator(CELL)
        for k in range(50):
            est.add_rest(_frame(k, q_rest, z, z, _true_gripper(GAP_CLOSED), b, GAP_CLOSED))
        phi_load = _true_gripper(GAP_HELD) + phi_obj
        est.start(_frame(100, q_rest, z, z, phi_load, b, GAP_HELD), phi_obj, calibration)
        out = None
        for k in range(1, 800):
            q, qd, qdd = _motion(k)
            out = est.update(_frame(100 + k, q + q_rest - Q0, qd, qdd, phi_load, b, GAP_HELD))
        results[name] = out.phi
    err_nom = abs(results["nominal"][0] - phi_obj[0])
    err_cal = abs(results["calibrated"][0] - phi_obj[0])
    assert err_nom > 0.005  # the 12 g calibration error (and the biases) stay in the nominal estimate
    assert err_cal < 2e-4
    np.testing.assert_allclose(results["calibrated"][1:4], phi_obj[1:4], atol=3e-5)
