"""Choosing the sinusoids superposed on the hand joints (paper Sec. III-C): amplitudes and
frequencies on joints 4-6 so the stacked data matrix of the transfer stays well conditioned, the
commanded motion within the arm's limits, and the transfer short.

Each candidate is a :meth:`SinusoidalExcitation.default` (two incommensurate sinusoids per hand
joint) scaled by an amplitude and a base frequency. It is feasible when the limits left for the base
trajectory (``JointLimits.reduced`` by the superposition's peaks) stay positive. Its transfer is
sampled offline exactly as ``move_joints`` commands it (ruckig at the reduced limits plus the
windowed sinusoids), and the condition number is that of the stacked, column-normalised regressor
[V, E6] (offsets included, as estimated) from the commanded motion through the forward kinematics.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from binpick.dynamics.load_model import data_matrix
from binpick.robot import RX60, ArmParameters, tool_motion
from services.estimation.inertial import augment_with_offset
from services.estimation.motion import JointLimits, JointMotion, MotionSample, SinusoidalExcitation, limit_violations


def make_excitation(amplitude_rad: float, base_frequency_hz: float, ramp_s: float) -> SinusoidalExcitation:
    """The candidate family: :meth:`SinusoidalExcitation.default` with its window's ramp ``ramp_s``
    (a longer ramp keeps the window's jerk within the wrist's limits)."""
    return replace(SinusoidalExcitation.default(amplitude_rad=amplitude_rad, base_frequency_hz=base_frequency_hz), ramp_s=ramp_s)


@dataclass(frozen=True)
class ExcitationCandidate:
    amplitude_rad: float
    base_frequency_hz: float
    feasible: bool
    duration_s: float = float("nan")       # transfer duration with this superposition
    condition: float = float("inf")        # of the stacked, column-normalised [V, E6]
    violations: tuple[str, ...] = ()       # limit violations of the sampled command (should be none)
    reason: str = ""


def sample_transfer(q_from: np.ndarray, q_to: np.ndarray, limits: JointLimits, excitation: SinusoidalExcitation | None,
                    dt_s: float = 0.002) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The commanded (q, qd, qdd) (N, 6) of a rest-to-rest transfer with ``excitation`` superposed,
    as ``move_joints`` commands it; and its duration (s)."""
    base_limits = limits.reduced(*excitation.peaks()) if excitation is not None else limits
    motion = JointMotion(np.asarray(q_from, float), base_limits, dt_s)
    motion.set_target(np.asarray(q_to, float))
    qs, qds, qdds = [], [], []
    k = 0
    duration = None
    while True:
        base = motion.step()
        k += 1
        if duration is None:
            duration = motion.duration_s
        sp = base
        if excitation is not None:
            dq, dqd, dqdd, _ = excitation.sample(k * dt_s, duration_s=duration)
            sp = MotionSample(base.position_rad + dq, base.velocity_rad_s + dqd, base.acceleration_rad_s2 + dqdd)
        qs.append(sp.position_rad.copy())
        qds.append(sp.velocity_rad_s.copy())
        qdds.append(sp.acceleration_rad_s2.copy())
        if motion.finished:
            break
    return np.array(qs), np.array(qds), np.array(qdds), float(duration)


def stacked_condition_number(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, X_FS: np.ndarray,
                             params: ArmParameters = RX60, stride: int = 5) -> float:
    """Condition number of the stacked regressor [V, E6] (every ``stride``-th sample), columns
    scaled to unit norm (so units do not count), from joint motion through the kinematics."""
    rows = []
    V = np.empty((6, 10))
    for k in range(0, len(q), stride):
        m = tool_motion(q[k], qd[k], qdd[k], params, X_FT=X_FS)
        data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T, out=V)
        rows.append(augment_with_offset(V))
    A = np.vstack(rows)
    norms = np.linalg.norm(A, axis=0)
    return float(np.linalg.cond(A / np.where(norms > 0, norms, 1.0)))


def evaluate_excitations(q_from: np.ndarray, q_to: np.ndarray, limits: JointLimits, X_FS: np.ndarray,
                         amplitudes_rad=(0.1, 0.15, 0.2, 0.25), base_frequencies_hz=(0.8, 1.1, 1.4),
                         ramp_s: float = 0.4, params: ArmParameters = RX60, dt_s: float = 0.002) -> list[ExcitationCandidate]:
    """Every candidate of the grid, with its duration and condition number (infeasible ones say why)."""
    out = []
    for a in amplitudes_rad:
        for f in base_frequencies_hz:
            exc = make_excitation(a, f, ramp_s)
            try:
                q, qd, qdd, T = sample_transfer(q_from, q_to, limits, exc, dt_s)
            except ValueError as err:
                out.append(ExcitationCandidate(a, f, False, reason=str(err)))
                continue
            viol = tuple(limit_violations(q, dt_s, limits, tolerance=1e-3))
            out.append(ExcitationCandidate(a, f, not viol, T, stacked_condition_number(q, qd, qdd, X_FS, params), viol))
    return out


def choose_excitation(candidates: list[ExcitationCandidate], max_condition: float) -> ExcitationCandidate:
    """The shortest feasible transfer whose condition number is at most ``max_condition`` (else the
    best-conditioned feasible one)."""
    feasible = [c for c in candidates if c.feasible]
    if not feasible:
        raise ValueError("no feasible excitation among the candidates")
    good = [c for c in feasible if c.condition <= max_condition]
    if good:
        return min(good, key=lambda c: c.duration_s)
    return min(feasible, key=lambda c: c.condition)
