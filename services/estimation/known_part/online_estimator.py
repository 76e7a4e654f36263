"""The per-cycle online estimator of a grasped part's inertial parameters (paper Sec. III-A).

Turns the controller's SensorFrames into estimates of phi_obj in S:

* **rest offset**: before grasping, the gripper alone is held still; with the gripper's nominal
  parameters at the measured jaw gap, the JR3's offset follows (``add_rest`` / ``offset_from_rest``);
* **regressor V** from the JR3's accelerometers (specific force and angular acceleration at S) and the
  ADIS gyro rotated into S with the cell's X_SI;
* **instruments Z** from the encoders through :class:`EncoderKalmanFilter` and the forward kinematics;
* **IV** on [phi; offset] (16 parameters; the recursive estimate in information form, see
  :mod:`.batch_iv`) with the prior on the offset from the rest reference and the
  effective weight (residual covariance incl. the regressor's own noise, at the current estimate);
* **Eq. 4**: the gripper's nominal phi at the measured jaw gap subtracted;
* **physical consistency**: the object's estimate projected onto the rigid-body set (pseudo-inertia
  positive semidefinite, :mod:`services.estimation.inertial.physical_consistency`) before anything
  uses it (the stop rule's features, the pose hypotheses, the arm's payload, the published
  estimate); the raw estimate is kept alongside. The IV itself stays unconstrained: its effective
  weight is linearised at its own (raw) estimate, a noise model that needs no rigid body (R_eff is
  positive definite for any phi), so the raw estimate is the plain IV whose efficiency the tests check.

Pure: arrays in, arrays out; time is the frames' step count.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.dynamics.load_model import G_W
from binpick.robot import RX60, ArmParameters, tool_motion
from services.estimation.inertial import (
    N_PARAMS_WITH_OFFSET,
    EncoderInstrumentSource,
    EncoderKalmanFilter,
    augment_with_offset,
    data_matrix_from_inertial,
    effective_wrench_covariance,
    offset_from_rest,
    project_to_physical,
    split_offset,
    subtract_gripper,
)
from services.estimation.sensor_frame import SensorFrame

from .batch_iv import InformationFormIV
from .gripper_calibration import GripperCalibrationResult
from .sensor_noise import SensorNoise


@dataclass(frozen=True)
class EstimatorSettings:
    """Tuning of the online estimator.

    Attributes:
        encoder_counts_per_rev: encoder resolution (the quantum of the Kalman filter's measurement).
        kalman_snap_var: process noise of the constant-jerk Kalman filter (rad^2/s^8).
        settle_cycles: cycles the Kalman filter runs before its output is used.
        offset_drift_std: extra one-sigma on the rest offset for drift since the reference (N, N m).
        plausible_mass_rel, plausible_com_m: when the current estimate may set the effective weight.
        gate_chi2: samples whose normalised innovation e^T R_eff^-1 e exceeds this are left out
            (counted in ``rejected``), once ``gate_after_samples`` samples are in.
        gate_max_consecutive: after this many left out in a row the samples are taken again: a
            contact is brief, a lasting misfit means the estimate is what is wrong (measured: a
            gate that never reopened froze an early, poor estimate for the whole transfer).
    """

    encoder_counts_per_rev: int = 2**20
    kalman_snap_var: float = 1e4
    settle_cycles: int = 10
    offset_drift_std: tuple[float, float] = (0.05, 0.003)
    plausible_mass_rel: float = 0.3
    plausible_com_m: float = 0.3
    gate_chi2: float = 200.0
    gate_after_samples: int = 250
    gate_max_consecutive: int = 25


@dataclass(frozen=True)
class ObjectEstimate:
    """One cycle's estimate of the object in S (after Eq. 4)."""

    phi: np.ndarray          # (10,) physically consistent (projected when phi_raw was not)
    covariance: np.ndarray   # (10, 10) the IV's covariance of phi_raw
    offset: np.ndarray       # (6,) JR3 offset [N; N m]
    samples: int             # samples in the recursion
    phi_raw: np.ndarray      # (10,) the IV estimate after Eq. 4, before the projection
    projected: bool          # phi_raw lay outside the consistent set (or on its boundary)


class OnlineInertialEstimator:
    """One grasp's estimation: ``add_rest`` frames (gripper alone, still), ``start`` once the part is
    held, then ``update`` every cycle of the estimation motion."""

    def __init__(self, cell: CellDescription, params: ArmParameters = RX60, noise: SensorNoise = SensorNoise(),
                 settings: EstimatorSettings = EstimatorSettings(), dt_s: float = 0.002):
        self.cell = cell
        self.params = params
        self.noise = noise
        self.settings = settings
        self.dt_s = dt_s
        self.R_SI = cell.X_SI[:3, :3].copy()
        self.g_B = cell.X_WB[:3, :3].T @ G_W
        self._rest_y: list[np.ndarray] = []
        self._rest_g: list[np.ndarray] = []
        self._rest_gap_m = 0.0
        self._est: InformationFormIV | None = None
        self._src: EncoderInstrumentSource | None = None
        self._phi_gripper = np.zeros(10)
        self._cycles = 0
        self._Va = np.empty((6, N_PARAMS_WITH_OFFSET))
        self._Za = np.empty((6, N_PARAMS_WITH_OFFSET))
        self._V = np.empty((6, 10))
        self._y = np.empty(6)
        self.last: ObjectEstimate | None = None

    # ---- before the grasp -----------------------------------------------------------------------
    def reset(self) -> None:
        self._rest_y.clear()
        self._rest_g.clear()
        self._est = None
        self._src = None
        self.last = None

    def add_rest(self, frame: SensorFrame) -> None:
        """One sample at rest with the gripper alone (no part)."""
        m = tool_motion(frame.q_rad, np.zeros(6), np.zeros(6), self.params, X_FT=self.cell.X_FS, g_B=self.g_B)
        self._rest_y.append(np.concatenate([frame.force_S_n, frame.torque_S_nm]))
        self._rest_g.append(m.g_T)
        self._rest_gap_m = float(frame.gripper_width_m)

    @property
    def rest_samples(self) -> int:
        return len(self._rest_y)

    def rest_offset(self) -> tuple[np.ndarray, np.ndarray]:
        """JR3 offset (6,) and its covariance from the rest samples (gripper's nominal phi at the gap)."""
        phi_g = self.cell.phi_gripper_S(self._rest_gap_m)
        return offset_from_rest(np.array(self._rest_y), np.array(self._rest_g), phi_g)

    # ---- the estimation motion ------------------------------------------------------------------
    def start(self, frame: SensorFrame, phi_obj_nominal_S: np.ndarray,
              calibration: GripperCalibrationResult | None = None) -> None:
        """Begin the estimation at the part's grasp (jaw gap from ``frame``); needs rest samples.

        With ``calibration`` (the wrist load estimated during the approach, see
        :mod:`.gripper_calibration`) Eq. 4 subtracts the calibrated gripper (moved to the jaw gap
        with the nominal jaws) and its covariance, the offset prior is the approach's offset, and
        the accelerometers' biases are taken off their signals.

        ``phi_obj_nominal_S`` (10,): the part's CAD parameters at a nominal grasp, in S. The
        effective weight is evaluated at the current estimate while that is plausible (mass within
        ``plausible_mass_rel`` of the nominal, centre of mass within ``plausible_com_m`` of S), else
        at the nominal: a weight taken at a wild early estimate feeds back into the next estimates
        (measured: it made the IV diverge on 3 of 6 emulator runs)."""
        if not self._rest_y:
            raise ValueError("no rest samples: call add_rest with the gripper alone first")
        s = self.settings
        drift = np.array([s.offset_drift_std[0]] * 3 + [s.offset_drift_std[1]] * 3)
        gap_m = float(frame.gripper_width_m)
        if calibration is None:
            b, cov_b = self.rest_offset()
            self._phi_gripper = self.cell.phi_gripper_S(gap_m)
            self._cov_gripper = None
            self._sf_bias = np.zeros(3)
            self._alpha_bias = np.zeros(3)
        else:
            b, cov_b = calibration.offset, calibration.offset_cov
            self._phi_gripper = calibration.phi + self.cell.phi_gripper_S(gap_m) - self.cell.phi_gripper_S(calibration.gap_m)
            self._cov_gripper = calibration.cov
            self._sf_bias = calibration.sf_bias_S
            self._alpha_bias = calibration.alpha_bias_S
        cov_b = cov_b + np.diag(drift**2)
        # No prior on phi; the rest offset enters the normal equations as prior information on the
        # offset block only.
        self._est = InformationFormIV(N_PARAMS_WITH_OFFSET)
        self._est.add_prior(slice(10, N_PARAMS_WITH_OFFSET), b, cov_b)
        self._phi_nominal = self._phi_gripper + np.asarray(phi_obj_nominal_S, float)
        self._m_nominal = float(phi_obj_nominal_S[0])
        self._phi_current = self._phi_nominal.copy()
        quantum = 2.0 * np.pi / s.encoder_counts_per_rev
        kf = EncoderKalmanFilter(6, self.dt_s, quantum, s.kalman_snap_var, order=4, q0_rad=np.asarray(frame.q_rad, float))
        self._src = EncoderInstrumentSource(kf, self.cell.X_FS, self.params, g_B=self.g_B)
        self._cycles = 0
        self.rejected = 0
        self.projected = 0
        self._gated_in_row = 0
        self.last = None

    @property
    def started(self) -> bool:
        return self._est is not None

    def update(self, frame: SensorFrame) -> ObjectEstimate | None:
        """Take one cycle's frame; the object's estimate once the Kalman filter has settled."""
        est, src, n = self._est, self._src, self.noise
        Z = src.update(frame.q_rad)
        self._cycles += 1
        if self._cycles <= self.settings.settle_cycles:
            return None
        w_S = self.R_SI @ frame.w_I_radps
        data_matrix_from_inertial(frame.a_S_jr3_mps2 - self._sf_bias, w_S, frame.alpha_S_jr3_radps2 - self._alpha_bias, out=self._V)
        augment_with_offset(self._V, out=self._Va)
        augment_with_offset(Z, out=self._Za)
        self._y[:3] = frame.force_S_n
        self._y[3:] = frame.torque_S_nm
        R_eff = effective_wrench_covariance(self._phi_current, w_S, n.wrench_cov, n.jr3_accel_sigma_mps2**2,
                                            n.gyro_sigma_radps**2, n.jr3_angaccel_sigma_radps2**2)
        if est.started and est.n_updates >= self.settings.gate_after_samples:
            # An outlier gate: a contact (the part touching something) is no inertial wrench.
            e = self._y - self._Va @ est.phi
            if float(e @ np.linalg.solve(R_eff, e)) > self.settings.gate_chi2:
                self._gated_in_row += 1
                if self._gated_in_row <= self.settings.gate_max_consecutive:
                    self.rejected += 1
                    return self.last
            else:
                self._gated_in_row = 0
        if not est.update(self._Va, self._Za, self._y, noise_cov=R_eff):
            return None
        phi_tot, b, cov_tot, _ = split_offset(est.phi, est.covariance)
        phi_obj_raw, cov_obj = subtract_gripper(phi_tot, cov_tot, self._phi_gripper, self._cov_gripper)
        proj = project_to_physical(phi_obj_raw)
        self.projected += proj.projected
        m_obj = phi_tot[0] - self._phi_gripper[0]
        plausible = (abs(m_obj - self._m_nominal) < self.settings.plausible_mass_rel * self._m_nominal
                     and np.linalg.norm(phi_tot[1:4]) < self.settings.plausible_com_m * phi_tot[0])
        self._phi_current = phi_tot if plausible else self._phi_nominal
        self.last = ObjectEstimate(proj.phi, cov_obj, b, est.n_updates, proj.phi_raw, proj.projected)
        return self.last
