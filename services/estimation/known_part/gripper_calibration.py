"""The wrist load calibrated online from the approach motion (the gripper alone, before the grasp).

Eq. 4 subtracts the gripper's parameters from the estimated total. With the nominal (calibrated)
gripper, its calibration error goes straight into the object: a 1 mm error of the gripper's centre
of mass moves the part's estimated centre of mass by m_g / m_obj mm, and through the parallel-axis
theorem (the rod's centre of mass hangs ~0.1 m below S) its smallest principal moment by several
times its own size (measured in the emulator: I1 off by +110 %, the stop rule never fired). The
approach to the grasp is a free motion of the gripper alone: the same weighted IV (regressor from
the JR3's accelerometers and the gyro, instruments from the encoders) on [phi_gripper; offset]
gives the gripper's mass and first moments to a fraction of a gram-metre. Its inertia is weakly
excited by the approach, so the nominal inertia enters as prior information with the calibration's
stated accuracy.

The same frames give the accelerometers' biases: over a rest-to-rest motion the mean difference
between the JR3's specific force (angular acceleration) and the encoders' through the kinematics
is the sensor's bias (the arm's oscillation and the filter's lag average out). A constant bias of
the accelerometers adds a constant wrench V_lin(beta) phi, which a free offset absorbs; with the
bias known, the offset that the transfer continues from is the JR3's own.

Pure: SensorFrames in, arrays out.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.dynamics.load_model import G_W, inertia_matrix
from binpick.robot import RX60, ArmParameters
from services.estimation.inertial import (
    N_PARAMS_WITH_OFFSET,
    EncoderInstrumentSource,
    EncoderKalmanFilter,
    augment_with_offset,
    data_matrix_from_inertial,
    effective_wrench_covariance,
)
from services.estimation.sensor_frame import SensorFrame

from .batch_iv import InformationFormIV
from .sensor_noise import SensorNoise


def bias_wrench(phi: np.ndarray, sf_bias_S: np.ndarray, alpha_bias_S: np.ndarray) -> np.ndarray:
    """The constant wrench (6,) that accelerometer biases add to V phi: V is linear in the specific
    force sf and the angular acceleration alpha, f = m sf + alpha x h + ..., tau = h x sf + I alpha
    + ..., so V(sf + b_sf, alpha + b_alpha) phi - V(sf, alpha) phi = [m b_sf + b_alpha x h;
    h x b_sf + I b_alpha] (h = m c)."""
    m, h = float(phi[0]), np.asarray(phi[1:4], float)
    I = inertia_matrix(phi)
    return np.concatenate([m * sf_bias_S + np.cross(alpha_bias_S, h), np.cross(h, sf_bias_S) + I @ alpha_bias_S])


@dataclass(frozen=True)
class GripperCalibrationResult:
    """What the approach gave: the wrist load's phi (10,) in S at jaw gap ``gap_m`` with its
    covariance, the JR3 offset (6,) at the end of the approach with its covariance (the offset of
    the bias-free signals), the accelerometers' biases in S (m/s^2, rad/s^2) and the sample count."""

    phi: np.ndarray
    cov: np.ndarray
    offset: np.ndarray
    offset_cov: np.ndarray
    sf_bias_S: np.ndarray
    alpha_bias_S: np.ndarray
    gap_m: float
    samples: int


class GripperCalibration:
    """``start`` at the beginning of the approach (gripper alone), ``update`` every cycle of the
    approach and the rest before the grasp, ``result`` before the jaws touch the part.

    Args:
        cell: the nominal cell (X_FS, X_SI, the gripper's nominal parameters).
        inertia_prior_rel: one-sigma of the nominal inertia about S, as a share of the nominal
            largest principal moment (the inertia's calibration accuracy).
        settle_cycles: cycles of the encoders' Kalman filter before its output is used.
    """

    def __init__(self, cell: CellDescription, params: ArmParameters = RX60, noise: SensorNoise = SensorNoise(),
                 dt_s: float = 0.002, inertia_prior_rel: float = 0.03, settle_cycles: int = 10,
                 encoder_counts_per_rev: int = 2**20, kalman_snap_var: float = 1e4):
        self.cell, self.params, self.noise, self.dt_s = cell, params, noise, dt_s
        self.inertia_prior_rel, self.settle_cycles = inertia_prior_rel, settle_cycles
        self.quantum_rad = 2.0 * np.pi / encoder_counts_per_rev
        self.kalman_snap_var = kalman_snap_var
        self.R_SI = cell.X_SI[:3, :3].copy()
        self.g_B = cell.X_WB[:3, :3].T @ G_W
        self._iv: InformationFormIV | None = None
        self._V = np.empty((6, 10))
        self._Va = np.empty((6, N_PARAMS_WITH_OFFSET))
        self._Za = np.empty((6, N_PARAMS_WITH_OFFSET))

    @property
    def started(self) -> bool:
        return self._iv is not None

    def start(self, frame: SensorFrame) -> None:
        self.gap_m = float(frame.gripper_width_m)
        self.phi_nominal = self.cell.phi_gripper_S(self.gap_m)
        self._iv = InformationFormIV(N_PARAMS_WITH_OFFSET)
        I_nom = inertia_matrix(self.phi_nominal)
        # about the gripper's own centre of mass: the moments the calibration is accurate to
        c = self.phi_nominal[1:4] / self.phi_nominal[0]
        I_com = I_nom - self.phi_nominal[0] * (float(c @ c) * np.eye(3) - np.outer(c, c))
        std = self.inertia_prior_rel * float(np.linalg.eigvalsh(I_com).max())
        self._iv.add_prior(slice(4, 10), self.phi_nominal[4:10], np.eye(6) * std**2)
        kf = EncoderKalmanFilter(6, self.dt_s, self.quantum_rad, self.kalman_snap_var, order=4,
                                 q0_rad=np.asarray(frame.q_rad, float))
        self._src = EncoderInstrumentSource(kf, self.cell.X_FS, self.params, g_B=self.g_B)
        self._cycles = 0
        self._sf_diff = np.zeros(3)
        self._alpha_diff = np.zeros(3)
        self._n_bias = 0

    def update(self, frame: SensorFrame) -> None:
        """One cycle of the gripper alone (moving or still)."""
        n = self.noise
        Z = self._src.update(frame.q_rad)
        self._cycles += 1
        if self._cycles <= self.settle_cycles:
            return
        m = self._src.motion
        self._sf_diff += frame.a_S_jr3_mps2 - (m.a_T - m.g_T)
        self._alpha_diff += frame.alpha_S_jr3_radps2 - m.alpha_T
        self._n_bias += 1
        w_S = self.R_SI @ frame.w_I_radps
        data_matrix_from_inertial(frame.a_S_jr3_mps2, w_S, frame.alpha_S_jr3_radps2, out=self._V)
        augment_with_offset(self._V, out=self._Va)
        augment_with_offset(Z, out=self._Za)
        R_eff = effective_wrench_covariance(self.phi_nominal, w_S, n.wrench_cov, n.jr3_accel_sigma_mps2**2,
                                            n.gyro_sigma_radps**2, n.jr3_angaccel_sigma_radps2**2)
        self._iv.update(self._Va, self._Za, np.r_[frame.force_S_n, frame.torque_S_nm], R_eff)

    def result(self, max_mass_rel: float = 0.1, max_com_m: float = 0.01) -> GripperCalibrationResult | None:
        """The calibration, or None when the approach did not determine it (too few samples, or a
        mass or centre of mass further than ``max_mass_rel`` / ``max_com_m`` from the nominal: the
        motion was too poor, or something touched the gripper)."""
        iv = self._iv
        if iv is None or not iv.started:
            return None
        cov = iv.covariance
        phi = iv.phi[:10].copy()
        m_nom = float(self.phi_nominal[0])
        dc = phi[1:4] / phi[0] - self.phi_nominal[1:4] / m_nom
        if abs(phi[0] - m_nom) > max_mass_rel * m_nom or float(np.linalg.norm(dc)) > max_com_m:
            return None
        sf_bias = self._sf_diff / self._n_bias
        alpha_bias = self._alpha_diff / self._n_bias
        # the free offset absorbed the biases' constant wrench: the JR3's own offset is
        offset = iv.phi[10:] + bias_wrench(phi, sf_bias, alpha_bias)
        return GripperCalibrationResult(phi, cov[:10, :10].copy(), offset, cov[10:, 10:].copy(), sf_bias, alpha_bias,
                                        self.gap_m, iv.n_updates)
