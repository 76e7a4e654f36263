"""An independent oracle for the production estimator: the held load's wrench from pinocchio's
rigid-body dynamics (not binpick's load model), white sensor noise at the levels the estimator is
told (SensorNoise), an offset that drifts by the amount it allows for, and the encoders quantised.

The motion is the transfer the known-part program commands (ruckig with the chosen sinusoids
superposed on the hand joints, :func:`sample_transfer`), through the arm's forward kinematics to S.
Each load goes through :class:`OnlineInertialEstimator` exactly as the controller feeds it: rest
samples of the gripper alone, ``start`` at the grasp, ``update`` every 2 ms cycle.

The Cramer-Rao bound is that of the linear model with the effective noise (the F/T noise plus the
regressor's own, first order, :func:`effective_wrench_covariance`) at the true load and motion,
with the true prior information on the offset (the rest mean and the drift): the bound for an
estimator of phi from the wrench and the inertial sensors.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from bench.estimation import commanded_transfer
from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import com, data_matrix, inertia_about_com, transform_phi
from binpick.geometry.transforms import make_X, rot_z
from binpick.robot import RX60, tool_motion
from services.estimation.config import ControllerConfig
from services.estimation.inertial import augment_with_offset, effective_wrench_covariance
from services.estimation.known_part.grasp_pose import known_part_description
from services.estimation.known_part.online_estimator import EstimatorSettings, ObjectEstimate, OnlineInertialEstimator
from services.estimation.known_part.sensor_noise import SensorNoise
from services.estimation.sensor_frame import SensorFrame

CELL = load_cell()
CONFIG = ControllerConfig()
NOISE = SensorNoise()
SETTINGS = EstimatorSettings()
G_B = CELL.X_WB[:3, :3].T @ np.array([0.0, 0.0, -9.81])
GAP_REST_M, GAP_HELD_M = 0.004, 0.0275
QUANTUM_RAD = 2.0 * np.pi / SETTINGS.encoder_counts_per_rev


@lru_cache(maxsize=1)
def transfer():
    """(q, qd, motions at S) of the commanded transfer from above the bin to above the feeder."""
    q, qd, motions, _ = commanded_transfer(CELL, CONFIG)
    return q, qd, motions


def _pin_inertia(phi: np.ndarray) -> pin.Inertia:
    return pin.Inertia(float(phi[0]), com(phi), inertia_about_com(phi))


class PinocchioWrench:
    """The wrench the sensor exerts on a rigid body attached at S (free-flyer joint at S): the
    joint force of pinocchio's RNEA, with gravity set in S for each sample."""

    def __init__(self, phi_S: np.ndarray):
        self.model = pin.Model()
        joint = self.model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "S")
        self.model.appendBodyToJoint(joint, _pin_inertia(phi_S), pin.SE3.Identity())
        self.data = self.model.createData()
        self.q0 = pin.neutral(self.model)

    def __call__(self, m) -> np.ndarray:
        """[f (N); tau about S (N m)] in S for a ToolMotion m (classic acceleration a_T)."""
        self.model.gravity = pin.Motion(np.asarray(m.g_T, float), np.zeros(3))
        v = np.r_[m.v_T, m.w_T]
        # pinocchio's spatial acceleration: the classic one less w x v
        a = np.r_[np.asarray(m.a_T) - np.cross(m.w_T, m.v_T), m.alpha_T]
        return np.array(pin.rnea(self.model, self.data, self.q0, v, a))


def rod_load(rng: np.random.Generator) -> np.ndarray:
    """The CAD piston rod in an inner grasp at a random angle and bore offset, a mass spread of 1%."""
    part = known_part_description("piston_rod")
    X_GO = make_X(rot_z(rng.uniform(-np.pi, np.pi)), np.array([0.0, rng.uniform(-0.004, 0.004), 0.5 * part.thickness_m - 0.012]))
    phi = transform_phi(part.phi_O, CELL.X_SG @ X_GO)
    return phi * (1.0 + rng.normal(0.0, 0.01))


@dataclass
class OracleRun:
    phi_obj: np.ndarray                     # (10,) truth
    estimates: dict[int, ObjectEstimate]    # cycle -> the estimator's output at the asked cycles
    crb: dict[int, np.ndarray]              # cycle -> (10, 10) Cramer-Rao bound of phi_obj
    ls: dict[int, np.ndarray]               # cycle -> (10,) weighted least squares (instruments = regressor)


def run(phi_obj: np.ndarray, seed: int, at_cycles: tuple[int, ...], noise: bool = True) -> OracleRun:
    """One load through the production estimator; estimates, bound and least squares at ``at_cycles``
    (cycle counts of the transfer, 1-based)."""
    rng = np.random.default_rng(seed)
    q, qd, motions = transfer()
    at = set(at_cycles)
    s = 1.0 if noise else 0.0
    R_SI = CELL.X_SI[:3, :3]
    wrench_sigma = np.sqrt(np.diag(NOISE.wrench_cov))
    drift_sigma = np.array([SETTINGS.offset_drift_std[0]] * 3 + [SETTINGS.offset_drift_std[1]] * 3)
    b_rest = rng.normal(0.0, [1.0, 1.0, 1.0, 0.05, 0.05, 0.05])
    b_transfer = b_rest + s * rng.normal(0.0, drift_sigma)
    phi_g_rest, phi_g_held = CELL.phi_gripper_S(GAP_REST_M), CELL.phi_gripper_S(GAP_HELD_M)
    phi_total = phi_g_held + phi_obj

    def frame(k, m, y, gap):
        q_enc = np.round(q[k] / QUANTUM_RAD) * QUANTUM_RAD if noise else q[k]
        y = y + s * rng.normal(0.0, wrench_sigma)
        sf = m.a_T - m.g_T + s * rng.normal(0.0, NOISE.jr3_accel_sigma_mps2, 3)
        alpha = m.alpha_T + s * rng.normal(0.0, NOISE.jr3_angaccel_sigma_radps2, 3)
        w_I = R_SI.T @ m.w_T + s * rng.normal(0.0, NOISE.gyro_sigma_radps, 3)
        return SensorFrame(k, k * 2_000_000, q_enc, qd[k], y[:3], y[3:], sf, alpha, w_I, np.zeros(3), gap, False, True)

    est = OnlineInertialEstimator(CELL, RX60, NOISE, SETTINGS, dt_s=CONFIG.dt_s)
    rest = PinocchioWrench(phi_g_rest)
    m0 = tool_motion(q[0], np.zeros(6), np.zeros(6), RX60, X_FT=CELL.X_FS, g_B=G_B)
    for _ in range(CONFIG.rest_cycles):
        est.add_rest(frame(0, m0, rest(m0) + b_rest, GAP_REST_M))
    b0, cov_b0 = est.rest_offset()
    prior_cov = cov_b0 + np.diag(drift_sigma**2)
    true_prior_info = np.linalg.inv(NOISE.wrench_cov / CONFIG.rest_cycles + np.diag(drift_sigma**2))
    held = PinocchioWrench(phi_total)
    est.start(frame(0, motions[0], held(motions[0]) + b_transfer, GAP_HELD_M), phi_obj)

    F = np.zeros((16, 16))
    F[10:, 10:] = true_prior_info
    A_ls = np.zeros((16, 16))
    A_ls[10:, 10:] = np.linalg.inv(prior_cov)
    r_ls = np.zeros(16)
    r_ls[10:] = A_ls[10:, 10:] @ b0
    V, Va = np.empty((6, 10)), np.empty((6, 16))
    out = OracleRun(phi_obj, {}, {}, {})
    for k in range(1, max(at) + 1):
        m = motions[k]
        fr = frame(k, m, held(m) + b_transfer, GAP_HELD_M)
        e = est.update(fr)
        if k > SETTINGS.settle_cycles:  # the samples the estimator takes in
            R = effective_wrench_covariance(phi_total, m.w_T, NOISE.wrench_cov, NOISE.jr3_accel_sigma_mps2**2,
                                            NOISE.gyro_sigma_radps**2, NOISE.jr3_angaccel_sigma_radps2**2)
            W = np.linalg.inv(R)
            augment_with_offset(data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T, out=V), out=Va)
            F += Va.T @ W @ Va
            augment_with_offset(data_matrix(fr.a_S_jr3_mps2, np.zeros(3), R_SI @ fr.w_I_radps, fr.alpha_S_jr3_radps2, out=V), out=Va)
            A_ls += Va.T @ W @ Va
            r_ls += Va.T @ W @ np.r_[fr.force_S_n, fr.torque_S_nm]
        if k in at:
            out.estimates[k] = e
            out.crb[k] = np.linalg.inv(F)[:10, :10]
            out.ls[k] = np.linalg.solve(A_ls, r_ls)[:10] - phi_g_held
    return out
