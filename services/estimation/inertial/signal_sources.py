"""The signal sources that build data matrices: inertial sensors (primary) and encoders (instruments).

The load model needs a - g (the specific force, what an accelerometer measures), w and alpha, all at
the S origin and in S axes:

* **inertial sensors** (JR3 accelerometers: specific force and alpha; ADIS IMU: w and specific
  force) give them directly, after moving the reading from the sensor's mounting point to the S
  origin (:func:`transfer_specific_force`);
* **encoders** through the Kalman filter and the forward kinematics give a, w, alpha of S and the
  gravity vector in S from the orientation (:class:`EncoderInstrumentSource`); their errors
  (quantisation, filter lag) are independent of the inertial sensors' noise.
"""

from __future__ import annotations

import numpy as np

from binpick.dynamics.load_model import PHI_SIZE, data_matrix
from binpick.robot import RX60, ArmParameters, ToolMotion, tool_motion

from .encoder_filter import EncoderKalmanFilter

__all__ = ["data_matrix_from_inertial", "transfer_specific_force", "EncoderInstrumentSource"]

_ZERO3 = np.zeros(3)


def data_matrix_from_inertial(
    specific_force_S: np.ndarray,
    w_S: np.ndarray,
    alpha_S: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """V (6, 10) from accelerometer/gyro signals at the S origin, in S.

    Args:
        specific_force_S: a_S - g_S (m/s^2): what an accelerometer reads (+9.81 up at rest).
        w_S: angular velocity (rad/s).
        alpha_S: angular acceleration (rad/s^2).
        out: optional preallocated (6, 10) array.
    """
    return data_matrix(specific_force_S, _ZERO3, w_S, alpha_S, out=out)


def transfer_specific_force(
    specific_force_A: np.ndarray, w: np.ndarray, alpha: np.ndarray, p_AS: np.ndarray
) -> np.ndarray:
    """Specific force at point S from the one at point A of the same rigid body (all in one frame):

        sf_S = sf_A + alpha x p_AS + w x (w x p_AS)

    Args:
        specific_force_A: (3,) accelerometer reading at A (m/s^2).
        w, alpha: (3,) angular velocity (rad/s) and acceleration (rad/s^2) of the body.
        p_AS: (3,) position of S relative to A (m), in the same frame.
    """
    return specific_force_A + np.cross(alpha, p_AS) + np.cross(w, np.cross(w, p_AS))


class EncoderInstrumentSource:
    """Encoder readings -> Kalman filter -> forward kinematics -> instrument data matrix Z (6, 10).

    Args:
        encoder_filter: the joints' Kalman filter (its dt_s is the cycle).
        X_FS: 4x4 pose of the sensor frame S in the flange frame F (m), from the cell's calibration.
        params: the arm's kinematic parameters.
        g_B: gravity in the robot base frame (m/s^2).
    """

    def __init__(
        self,
        encoder_filter: EncoderKalmanFilter,
        X_FS: np.ndarray,
        params: ArmParameters = RX60,
        g_B: np.ndarray = (0.0, 0.0, -9.81),
    ) -> None:
        self.filter = encoder_filter
        self.X_FS = np.asarray(X_FS, dtype=float)
        self.params = params
        self.g_B = np.asarray(g_B, dtype=float)
        self._Z = np.empty((6, PHI_SIZE))
        self.motion: ToolMotion | None = None

    def update(self, q_meas_rad: np.ndarray) -> np.ndarray:
        """Filter one cycle's encoder readings (6,) in rad; return Z (6, 10) (an internal buffer:
        copy it to keep it past the next call)."""
        self.filter.update(q_meas_rad)
        m = tool_motion(
            self.filter.q_rad,
            self.filter.qd_rad_s,
            self.filter.qdd_rad_s2,
            self.params,
            X_FT=self.X_FS,
            g_B=self.g_B,
        )
        self.motion = m
        return data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T, out=self._Z)
