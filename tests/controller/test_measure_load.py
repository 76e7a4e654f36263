"""The pick's weight measurement: the force along the accelerometer's specific force, so a ringing
arm structure does not read as weight (known answer: a rigid load f = m s plus a constant bias; the
bias enters as b.s/|s|^2, which changes with the window's mean s by ~1%, so within 1 g)."""
from types import SimpleNamespace

import numpy as np

from services.estimation.config import ControllerConfig
from services.estimation.motion import MotionSample
from services.estimation.programs.unknown_objects import measure_load


def _measure(mass_kg: float, bias_n: np.ndarray, phase_rad: float) -> tuple[np.ndarray, float]:
    cfg = ControllerConfig()
    ctl = SimpleNamespace(config=cfg, setpoint=MotionSample(np.zeros(6), np.zeros(6), np.zeros(6)), frame=None)
    gen = measure_load(ctl, cfg.tare_cycles)
    t = 0.0
    try:
        while True:
            # the wrist still rings at 12 Hz with 0.3 m/s^2 after the move (the structure's first modes)
            s = np.array([0.0, 0.0, 9.81]) + 0.3 * np.sin(2 * np.pi * 12.0 * t + phase_rad) * np.array([0.2, 0.1, 1.0])
            ctl.frame = SimpleNamespace(force_S_n=mass_kg * s + bias_n, torque_S_nm=np.zeros(3), a_S_jr3_mps2=s)
            next(gen)
            t += cfg.dt_s
    except StopIteration as stop:
        return stop.value


def test_part_mass_from_two_measurements_within_a_gram_despite_ringing_and_bias():
    bias = np.array([0.3, -0.2, 0.5])
    f_tare, m_tare = _measure(1.5, bias, 0.0)
    f_held, m_held = _measure(1.5 + 0.012, bias, 1.3)  # a 12 g toy, the arm ringing at another phase
    assert abs((m_held - m_tare) - 0.012) < 0.001
    # the gravity-only reading of the same samples is off by more than the toy's whole weight
    naive = float((f_held - f_tare)[2] / 9.81)
    assert abs(naive - 0.012) > 0.012
