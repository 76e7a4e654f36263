"""The pure pipeline of Sec. III end to end on a synthetic transfer motion (no transport):

rest reference (offset) -> encoders through the Kalman filter and the kinematics (instruments Z) and
noisy inertial sensors (regressor V) -> recursive IV with offsets -> Eq. (4) -> stop rule each cycle
-> at the firing cycle: pose hypotheses, pruning, the grasp pose."""

import numpy as np

from binpick.cell.gripper import load_gripper
from binpick.dynamics.load_model import transform_phi, wrench
from binpick.geometry.transforms import inv_X, make_X, rot_z
from binpick.robot import tool_motion
from services.estimation.grasp import GraspType, pose_hypotheses, score_hypotheses
from services.estimation.inertial import (
    N_PARAMS_WITH_OFFSET,
    EncoderInstrumentSource,
    EncoderKalmanFilter,
    FeatureUnscentedTransform,
    RecursiveInstrumentalVariables,
    ReferenceFeatures,
    StopRule,
    augment_with_offset,
    data_matrix_from_inertial,
    effective_wrench_covariance,
    invariant_features,
    offset_from_rest,
    offset_prior,
    split_offset,
    subtract_gripper,
)

from .parts import piston_rod
from .synthetic import phi_of, random_body
from .test_encoder_source import AMP, DT_S, OMEGA, Q0, QUANTUM_RAD
from .test_pose_hypotheses import _inner_grasp_at_small_bore

X_FS = make_X(np.eye(3), np.array([0.0, 0.0, 0.03]))
X_GS = make_X(rot_z(np.deg2rad(30.0)), np.array([0.0, 0.0, -0.12]))
SIG_Y = np.array([0.1, 0.1, 0.1, 0.005, 0.005, 0.005])  # N, N m
SIG_SF, SIG_W, SIG_AL = 0.3, 0.005, 1.0  # m/s^2, rad/s, rad/s^2


def _setup():
    part = piston_rod()
    phi_g = phi_of(*random_body(np.random.default_rng(1), (0.9, 1.1), 0.03)[:3])
    yaw = np.deg2rad(57.0)
    X_GO = _inner_grasp_at_small_bore(yaw)
    phi_obj = transform_phi(part.phi_O, inv_X(X_GS) @ X_GO)
    return part, phi_g, yaw, X_GO, phi_obj


def _run(seed, n, rule=None):
    """One transfer; returns (last cycle, phi_obj, cov_obj) at the firing cycle, or at the end."""
    rng = np.random.default_rng(seed)
    part, phi_g, _, _, phi_obj = _setup()
    bias = np.array([3.0, -2.0, 1.5, 0.2, -0.1, 0.05]) + rng.normal(0, 0.5, 6)

    # 1. At rest before the grasp (gripper only), 100 samples: the offset, then the prior.
    m0 = tool_motion(Q0, np.zeros(6), np.zeros(6), X_FT=X_FS)
    zero = np.zeros(3)
    y_rest = np.array([wrench(phi_g, zero, m0.g_T, zero, zero) + bias + rng.normal(0, SIG_Y) for _ in range(100)])
    b_ref, cov_b = offset_from_rest(y_rest, m0.g_T, phi_g)
    phi0, P0 = offset_prior(phi_g, np.diag([1.0] + [0.1] * 3 + [1e-2] * 6), b_ref, cov_b + np.eye(6) * 1e-2)

    # 2. The transfer motion with excitation, cycle by cycle.
    est = RecursiveInstrumentalVariables(N_PARAMS_WITH_OFFSET, phi0=phi0, P0=P0)
    src = EncoderInstrumentSource(EncoderKalmanFilter(6, DT_S, QUANTUM_RAD, 1e2, q0_rad=Q0), X_FS)
    Va = np.empty((6, N_PARAMS_WITH_OFFSET))
    Za = np.empty((6, N_PARAMS_WITH_OFFSET))
    V = np.empty((6, 10))
    for k in range(n):
        t = k * DT_S
        q = Q0 + AMP * np.sin(OMEGA * t)
        qd = AMP * OMEGA * np.cos(OMEGA * t)
        qdd = -AMP * OMEGA**2 * np.sin(OMEGA * t)
        mo = tool_motion(q, qd, qdd, X_FT=X_FS)
        y = wrench(phi_g + phi_obj, mo.a_T, mo.g_T, mo.w_T, mo.alpha_T) + bias + rng.normal(0, SIG_Y)
        w_meas = mo.w_T + rng.normal(0, SIG_W, 3)
        sf_meas = mo.a_T - mo.g_T + rng.normal(0, SIG_SF, 3)
        data_matrix_from_inertial(sf_meas, w_meas, mo.alpha_T + rng.normal(0, SIG_AL, 3), out=V)
        augment_with_offset(V, out=Va)
        augment_with_offset(src.update(np.round(q / QUANTUM_RAD) * QUANTUM_RAD), out=Za)
        if k < 100:
            continue  # the Kalman filter settles
        R_eff = effective_wrench_covariance(est.phi[:10], w_meas, np.diag(SIG_Y**2), SIG_SF**2, SIG_W**2, SIG_AL**2)
        est.update(Va, Za, y, noise_cov=R_eff)
        phi_tot, _, cov_tot, _ = split_offset(est.phi, est.covariance)
        p_o, c_o = subtract_gripper(phi_tot, cov_tot, phi_g)
        if rule is not None and rule.update(p_o, c_o, cycle=k).fired_now:
            return k, p_o, c_o
    return n - 1, p_o, c_o


def test_transfer_motion_estimate_fires_and_gives_the_grasp_pose():
    part, _, yaw, X_GO, _ = _setup()
    gripper = load_gripper("parallel_jaw")
    # Sigma_fQ from a dedicated estimation run (another seed, 4 s): the precision to wait for.
    _, p_ded, c_ded = _run(seed=7, n=2000)
    _, cov_ref = FeatureUnscentedTransform()(p_ded, c_ded)
    reference = ReferenceFeatures.from_covariance(invariant_features(part.phi_O), cov_ref)
    rule = StopRule(reference, StopRule.threshold_for(0.95))
    n = 4000
    fired_at, phi_at_fire, _ = _run(seed=2024, n=n, rule=rule)
    assert rule.fired and rule.fired_cycle == fired_at < n - 1
    # 3. At the firing cycle: the invariant features are right and the grasp pose follows.
    f, f_true = invariant_features(phi_at_fire), invariant_features(part.phi_O)
    assert abs(f[0] - f_true[0]) / f_true[0] < 0.01
    scored = score_hypotheses(pose_hypotheses(phi_at_fire, part, X_GS), part, gripper, GraspType.INNER)
    R = scored[0].hypothesis.X_GO[:3, :3]
    yaw_err = np.rad2deg(np.angle(np.exp(1j * (np.arctan2(R[1, 0], R[0, 0]) - yaw))))
    assert abs(yaw_err) < 2.0, yaw_err
    assert np.linalg.norm(scored[0].hypothesis.X_GO[:3, 3] - X_GO[:3, 3]) < 0.005
