"""The encoder source: Kalman-filtered quantised encoders through the forward kinematics, and the
instrumental-variables estimate with V from noisy inertial sensors and Z from the encoders."""

import numpy as np
import pytest

from binpick.dynamics.load_model import data_matrix, wrench
from binpick.robot import tool_motion
from services.estimation.inertial import (
    EncoderInstrumentSource,
    EncoderKalmanFilter,
    RecursiveInstrumentalVariables,
    RecursiveLeastSquares,
    data_matrix_from_inertial,
    transfer_specific_force,
)

from .synthetic import phi_of, random_body

DT_S = 0.002
QUANTUM_RAD = 2e-5
Q0 = np.array([0.0, 0.4, 1.2, 0.0, 0.8, 0.0])
AMP = np.array([0.3, 0.2, 0.25, 0.4, 0.4, 0.5])
OMEGA = 2 * np.pi * np.array([0.3, 0.4, 0.35, 1.3, 1.7, 2.1])
X_FS = np.eye(4)
X_FS[:3, 3] = [0.0, 0.0, 0.03]


def _joint_trajectory(n):
    t = np.arange(n)[:, None] * DT_S
    q = Q0 + AMP * np.sin(OMEGA * t)
    qd = AMP * OMEGA * np.cos(OMEGA * t)
    qdd = -AMP * OMEGA**2 * np.sin(OMEGA * t)
    return q, qd, qdd


def _filter(order=4, var=1e2):
    kf = EncoderKalmanFilter(6, DT_S, QUANTUM_RAD, var, order=order, q0_rad=Q0)
    return kf


@pytest.mark.parametrize("order,var", [(4, 1e2), (3, 1.0)])
def test_filter_tracks_velocity_and_acceleration_of_quantised_sinusoids(order, var):
    n = 2000
    q, qd, qdd = _joint_trajectory(n)
    kf = _filter(order, var)
    err_qd, err_qdd = [], []
    for k in range(n):
        kf.update(np.round(q[k] / QUANTUM_RAD) * QUANTUM_RAD)
        err_qd.append(kf.qd_rad_s - qd[k])
        err_qdd.append(kf.qdd_rad_s2 - qdd[k])
    rms_qd = np.sqrt(np.mean(np.square(err_qd[500:]), axis=0))
    rms_qdd = np.sqrt(np.mean(np.square(err_qdd[500:]), axis=0))
    # Hand joints (fast sinusoids): acceleration within a few percent of the amplitude.
    assert np.all(rms_qdd[3:] < 0.05 * AMP[3:] * OMEGA[3:] ** 2), rms_qdd / (AMP * OMEGA**2)
    assert np.all(rms_qd < 0.01 * AMP * OMEGA)
    # The quantisation is filtered: positions better than one step.
    assert np.all(np.abs(kf.q_rad - q[-1]) < QUANTUM_RAD)


def test_instrument_matrix_follows_the_exact_sensor_motion():
    n = 1500
    q, qd, qdd = _joint_trajectory(n)
    src = EncoderInstrumentSource(_filter(), X_FS)
    rel = []
    for k in range(n):
        Z = src.update(np.round(q[k] / QUANTUM_RAD) * QUANTUM_RAD).copy()
        m = tool_motion(q[k], qd[k], qdd[k], X_FT=X_FS)
        V = data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T)
        if k >= 500:
            rel.append(np.linalg.norm(Z - V) / np.linalg.norm(V))
    assert np.median(rel) < 0.02


def test_transfer_specific_force_is_the_rigid_body_acceleration_field():
    rng = np.random.default_rng(4)
    w, alpha, p = rng.normal(size=(3, 3))
    sf_A = rng.normal(size=3)
    sf_S = transfer_specific_force(sf_A, w, alpha, p)
    np.testing.assert_allclose(sf_S - sf_A, np.cross(alpha, p) + np.cross(w, np.cross(w, p)))
    # Moving back undoes it.
    np.testing.assert_allclose(transfer_specific_force(sf_S, w, alpha, -p), sf_A, atol=1e-12)


def test_iv_with_encoder_instruments_is_accurate_where_rls_is_biased():
    rng = np.random.default_rng(21)
    m, p, I_C, _ = random_body(np.random.default_rng(8), mass_range=(1.0, 1.5), com_radius_m=0.06)
    phi = phi_of(m, p, I_C)
    n = 4000
    q, qd, qdd = _joint_trajectory(n)
    src = EncoderInstrumentSource(_filter(), X_FS)
    sig_y = np.array([0.2, 0.2, 0.2, 0.01, 0.01, 0.01])
    W = np.diag(1.0 / sig_y**2)
    riv = RecursiveInstrumentalVariables(10, weight=W)
    rls = RecursiveLeastSquares(10, weight=W)
    V = np.empty((6, 10))
    for k in range(n):
        Z = src.update(np.round(q[k] / QUANTUM_RAD) * QUANTUM_RAD)
        mo = tool_motion(q[k], qd[k], qdd[k], X_FT=X_FS)
        y = wrench(phi, mo.a_T, mo.g_T, mo.w_T, mo.alpha_T) + rng.normal(0.0, sig_y)
        # Inertial sensors: accelerometer (specific force), gyro, angular acceleration, all noisy.
        sf = mo.a_T - mo.g_T + rng.normal(0.0, 1.5, 3)
        data_matrix_from_inertial(sf, mo.w_T + rng.normal(0.0, 0.01, 3), mo.alpha_T + rng.normal(0.0, 3.0, 3), out=V)
        if k >= 250:  # let the Kalman filter settle first
            riv.update(V, Z, y)
            rls.update(V, y)
    assert abs(riv.phi[0] - m) / m < 0.005
    np.testing.assert_allclose(riv.phi[1:4] / riv.phi[0], p, atol=2e-3)
    assert (rls.phi[0] - m) / m < -0.01  # attenuated by the accelerometer noise
