"""All sensor samples of one emulator step (one 2 ms control cycle), as the controller reads them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SensorFrame:
    """Samples sharing one step index and stamp. Vectors in the sensor's own frame (JR3: S, IMU: I)."""

    step: int
    stamp_ns: int
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    force_S_n: np.ndarray
    torque_S_nm: np.ndarray
    a_S_jr3_mps2: np.ndarray        # JR3's linear acceleration channel
    alpha_S_jr3_radps2: np.ndarray  # JR3's angular acceleration channel
    w_I_radps: np.ndarray           # ADIS angular rate
    a_I_mps2: np.ndarray            # ADIS specific force
    gripper_width_m: float
    gripper_closed: bool            # the gripper reports CLOSED (jaws stopped after closing)
    gripper_open: bool              # the gripper reports OPEN

    @property
    def t_s(self) -> float:
        return self.stamp_ns * 1e-9
