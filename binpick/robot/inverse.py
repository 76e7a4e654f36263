"""Analytic inverse kinematics of the spherical-wrist arm (OPW structure), with reach and limit checks.

The wrist centre C = flange position - c4 * (flange z axis) fixes joints 1-3 (two shoulder
solutions: front and back, times two elbow solutions: up and down), the remaining rotation fixes
joints 4-6 (two wrist solutions: q5 > 0 and q5 < 0), so up to 8 solutions.

Degenerate cases (documented behaviour):
* Wrist singularity, ``|sin q5| < WRIST_SINGULAR_TOL`` (J4 and J6 axes aligned): only q4 + q6 (or
  q4 - q6 at q5 = pi) is determined; q4 keeps the seed's value, q6 takes the rest, and the mirror
  wrist solution is not listed separately. FK(IK(X)) stays exact (to about 1e-10). Close to the
  singularity q4 and q6 swing fast with small pose changes, as on a real arm.
* Shoulder singularity with b = 0 (wrist centre on the J1 axis): q1 keeps the seed's value.
* Stretched or folded elbow (cosine of the elbow angle within 1e-12 of +-1, i.e. the wrist centre
  within about 1e-13 m of the reachable shell's boundary): the elbow is taken as exactly straight
  (or folded), the two elbow solutions coincide and are listed once.

Joints whose range exceeds 2 pi (J4, J6 on the RX60) can reach an angle in more than one way; each
solution takes, per joint, the in-range representative (angle + k 2 pi) nearest the seed.
"""

from __future__ import annotations

import math

import numpy as np

from binpick.robot.errors import JointLimitViolation, UnreachablePose
from binpick.robot.parameters import N_JOINTS, ArmParameters, RX60

__all__ = [
    "WRIST_SINGULAR_TOL",
    "inverse_kinematics",
    "inverse_kinematics_all",
    "check_joint_limits",
    "joint_distance",
]

WRIST_SINGULAR_TOL = 1e-10
_LIMIT_TOL_RAD = 1e-9  # slack on joint limits so FK(q at a limit) round-trips
_REACH_TOL = 1e-12
_ELBOW_SNAP = 1e-12  # on the cosine of the elbow angle
_TWO_PI = 2.0 * math.pi


def _validate_pose(X_BF: np.ndarray) -> np.ndarray:
    X = np.asarray(X_BF, dtype=float)
    if X.shape != (4, 4) or not np.all(np.isfinite(X)):
        raise ValueError(f"pose must be a finite 4x4 homogeneous matrix, got shape {X.shape}")
    R = X[:3, :3]
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > 1e-6 or np.linalg.det(R) < 0.0:
        raise ValueError(f"pose rotation is not a proper rotation (orthonormality error {err:.1e})")
    return X


def _wrap(a: float) -> float:
    """Angle in (-pi, pi]."""
    a = math.fmod(a + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


def _arm_solutions(X: np.ndarray, params: ArmParameters, seed: np.ndarray) -> list[tuple[float, ...]]:
    """Joints 1..3 candidates (wrapped) for the wrist centre of X; raises UnreachablePose."""
    R = X[:3, :3]
    p_C = X[:3, 3] - params.c4_m * R[:, 2]
    cx, cy, cz = (float(v) for v in p_C)
    b = params.b_m
    r2 = cx * cx + cy * cy
    if r2 < b * b * (1.0 - _REACH_TOL) - _REACH_TOL:
        raise UnreachablePose(
            f"wrist centre {math.sqrt(r2) * 1e3:.1f} mm from the joint-1 axis, closer than the "
            f"lateral offset b = {abs(b) * 1e3:.1f} mm allows"
        )
    s = math.sqrt(max(r2 - b * b, 0.0))
    if r2 < 1e-24 and abs(b) < 1e-12:
        # Shoulder singularity: any q1 works; keep the seed's.
        base = [float(seed[0]), float(seed[0]) + math.pi]
        shoulder = [(_wrap(q1), 0.0) for q1 in base]
    else:
        ang = math.atan2(cy, cx)
        shoulder = [(_wrap(ang - math.atan2(b, sx)), sx) for sx in (s, -s)]
        if s == 0.0:
            shoulder = shoulder[:1]

    c2 = params.c2_m
    L3 = math.hypot(params.a2_m, params.c3_m)
    psi = math.atan2(params.a2_m, params.c3_m)
    out = []
    reasons = []
    for q1, sx in shoulder:
        u = sx - params.a1_m
        v = cz - params.c1_m
        d2 = u * u + v * v
        D = (d2 - c2 * c2 - L3 * L3) / (2.0 * c2 * L3)
        if D > 1.0 + _REACH_TOL:
            reasons.append(
                f"wrist centre {math.sqrt(d2) * 1e3:.1f} mm from the shoulder (joint 2), beyond the "
                f"reach of {(c2 + L3) * 1e3:.1f} mm"
            )
            continue
        if D < -1.0 - _REACH_TOL:
            reasons.append(
                f"wrist centre {math.sqrt(d2) * 1e3:.1f} mm from the shoulder (joint 2), closer than "
                f"the folded arm's {abs(c2 - L3) * 1e3:.1f} mm"
            )
            continue
        # Snap a (numerically) stretched or folded elbow to exactly straight: it moves the wrist
        # centre by about 1e-13 m and keeps the two coinciding elbow solutions from splitting
        # into a pair about 1e-7 rad apart.
        phi = 0.0 if D >= 1.0 - _ELBOW_SNAP else math.pi if D <= -1.0 + _ELBOW_SNAP else math.acos(D)
        for ph in (phi, -phi) if 0.0 < phi < math.pi else (phi,):
            q2 = math.atan2(u, v) - math.atan2(L3 * math.sin(ph), c2 + L3 * math.cos(ph))
            q3 = ph - psi
            out.append((q1, _wrap(q2), _wrap(q3)))
    if not out:
        # Both shoulder solutions fail the same way when a1 = 0; say it once.
        raise UnreachablePose("; ".join(dict.fromkeys(reasons)))
    return out


def _wrist_solutions(R_BF: np.ndarray, q123, seed: np.ndarray) -> list[tuple[float, float, float]]:
    """Joints 4..6 (wrapped) with R_B3 Rz(q4) Ry(q5) Rz(q6) = R_BF."""
    q1, q2, q3 = q123
    c1, s1 = math.cos(q1), math.sin(q1)
    c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
    R_B3 = np.array([[c1 * c23, -s1, c1 * s23], [s1 * c23, c1, s1 * s23], [-s23, 0.0, c23]])
    M = R_B3.T @ R_BF
    s5 = math.hypot(M[0, 2], M[1, 2])
    q5_abs = math.atan2(s5, M[2, 2])
    if s5 < WRIST_SINGULAR_TOL:
        pairs = [(float(seed[3]), q5_abs if M[2, 2] > 0.0 else math.pi)]
    else:
        q4 = math.atan2(M[1, 2], M[0, 2])
        pairs = [(q4, q5_abs), (q4 + math.pi, -q5_abs)]
    out = []
    for q4, q5 in pairs:
        # q6 from the residual rotation Rz(q6) = (Rz(q4) Ry(q5))^T M: consistent with the chosen q4, q5
        # even next to the singularity.
        c4, s4, c5, s5_ = math.cos(q4), math.sin(q4), math.cos(q5), math.sin(q5)
        # Rows 0 and 1 of (Rz(q4) Ry(q5))^T = Ry(-q5) Rz(-q4), applied to M's columns 0 and 1.
        r0 = (c5 * c4, c5 * s4, -s5_)
        r1 = (-s4, c4, 0.0)
        m00 = r0[0] * M[0, 0] + r0[1] * M[1, 0] + r0[2] * M[2, 0]
        m10 = r1[0] * M[0, 0] + r1[1] * M[1, 0]
        out.append((_wrap(q4), _wrap(q5), _wrap(math.atan2(m10, m00))))
    return out


def joint_distance(q_a: np.ndarray, q_b: np.ndarray, params: ArmParameters = RX60) -> np.ndarray:
    """Squared joint distance weighted by each joint's velocity limit (s^2): sum(((qa - qb)/vmax)^2).

    Broadcasts over leading axes; the IK's measure of "closest to the seed".
    """
    vmax = np.asarray(params.velocity_limit_rad_s)
    d = (np.asarray(q_a) - np.asarray(q_b)) / vmax
    return np.sum(d * d, axis=-1)


def _fit_limits(q: tuple[float, ...], seed: np.ndarray, params: ArmParameters):
    """Per joint, the in-range representative q + k 2 pi nearest the seed; or the violations."""
    out = np.empty(N_JOINTS)
    bad = []
    for j in range(N_JOINTS):
        lo, hi = params.joint_lower_rad[j], params.joint_upper_rad[j]
        best = None
        for k in (-2, -1, 0, 1, 2):
            v = q[j] + k * _TWO_PI
            if lo - _LIMIT_TOL_RAD <= v <= hi + _LIMIT_TOL_RAD:
                if best is None or abs(v - seed[j]) < abs(best - seed[j]):
                    best = v
        if best is None:
            bad.append(
                f"J{j + 1} = {math.degrees(q[j]):.2f} deg outside "
                f"[{math.degrees(lo):.2f}, {math.degrees(hi):.2f}]"
            )
        else:
            out[j] = min(hi, max(lo, best))
    return (out, None) if not bad else (None, ", ".join(bad))


def _candidates(X_BF, params: ArmParameters, seed: np.ndarray) -> list[tuple[float, ...]]:
    X = _validate_pose(X_BF)
    sols = []
    for q123 in _arm_solutions(X, params, seed):
        for q456 in _wrist_solutions(X[:3, :3], q123, seed):
            q = q123 + q456
            if all(
                max(abs(_wrap(a - b)) for a, b in zip(q, other)) > 1e-9 for other in sols
            ):
                sols.append(q)
    return sols


def inverse_kinematics_all(
    X_BF: np.ndarray,
    params: ArmParameters = RX60,
    within_limits: bool = True,
    q_seed: np.ndarray | None = None,
) -> np.ndarray:
    """All joint solutions (k, 6) in rad that put the flange at pose X_BF (4x4, metres, in B).

    Order: shoulder front/back x elbow (+/-) x wrist (q5 > 0 first). With ``within_limits`` only
    solutions inside the joint limits are returned, each joint angle taken as the in-range
    representative nearest q_seed (default: the home pose); otherwise angles are wrapped to (-pi, pi].

    Raises:
        UnreachablePose: no solution exists (out of reach); the message says which check failed.
        JointLimitViolation: ``within_limits`` and every solution leaves the joint limits.
        ValueError: X_BF is not a proper homogeneous transform.
    """
    seed = np.asarray(params.q_home_rad if q_seed is None else q_seed, dtype=float)
    cands = _candidates(X_BF, params, seed)
    if not within_limits:
        return np.array(cands, dtype=float).reshape(-1, N_JOINTS)
    ok, reasons = [], []
    for q in cands:
        fitted, why = _fit_limits(q, seed, params)
        if fitted is None:
            reasons.append(why)
        else:
            ok.append(fitted)
    if not ok:
        raise JointLimitViolation(
            f"pose is within reach but all {len(cands)} solutions leave the joint limits: "
            + "; ".join(f"solution {i + 1}: {r}" for i, r in enumerate(reasons))
        )
    return np.array(ok)


def inverse_kinematics(
    X_BF: np.ndarray, params: ArmParameters = RX60, q_seed: np.ndarray | None = None
) -> np.ndarray:
    """The joint solution (6,) in rad, within limits, closest to q_seed, for flange pose X_BF.

    Closeness is :func:`joint_distance` (joint differences weighted by the velocity limits, i.e. the
    solution the arm reaches soonest); q_seed defaults to the home pose. For a tool frame T with pose
    X_FT on the flange and a target X_BT, pass ``X_BT @ inv(X_FT)``.

    Raises:
        UnreachablePose, JointLimitViolation, ValueError: as :func:`inverse_kinematics_all`.
    """
    seed = np.asarray(params.q_home_rad if q_seed is None else q_seed, dtype=float)
    sols = inverse_kinematics_all(X_BF, params, within_limits=True, q_seed=seed)
    return sols[int(np.argmin(joint_distance(sols, seed, params)))].copy()


def check_joint_limits(q_rad: np.ndarray, params: ArmParameters = RX60) -> None:
    """Raise JointLimitViolation naming every joint of q_rad (rad) outside its limits."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
        raise JointLimitViolation(f"joint vector must be 6 finite angles, got {q!r}")
    bad = [
        f"J{j + 1} = {math.degrees(q[j]):.2f} deg outside "
        f"[{math.degrees(params.joint_lower_rad[j]):.2f}, {math.degrees(params.joint_upper_rad[j]):.2f}]"
        for j in range(N_JOINTS)
        if not (params.joint_lower_rad[j] <= q[j] <= params.joint_upper_rad[j])
    ]
    if bad:
        raise JointLimitViolation("joint limits exceeded: " + ", ".join(bad))
