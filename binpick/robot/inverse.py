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
* Stretched or folded elbow (cosine of the elbow angle within 2e-15 of +-1, i.e. within rounding):
  the elbow is taken as exactly straight (or folded), the two elbow solutions coincide and are
  listed once. Next to this singularity the elbow angle is ill-conditioned (an error of 1e-16 in
  its cosine moves it by 1e-8 rad); the flange pose stays exact, the wrist absorbs the rest.
* Joint limits: next to a singularity joint angles are ill-conditioned, so a pose made from a
  joint vector at a limit may come back a hair (up to 1e-6 rad) outside it. Such a solution is
  clipped onto the limit, the wrist's other roll joint (J4 or J6) recomputed to absorb the change,
  and kept only if it still reproduces the pose to 1e-8 (m, and rotation-matrix entries).
  Every returned solution lies within the limits exactly. At a singularity and a limit at once,
  a pose may thus be refused with JointLimitViolation although a joint vector exactly at the
  limit produces it (the clip could not be absorbed).

Accuracy: FK(IK(X)) reproduces X to about 1e-12 in general, to 1e-8 for clipped solutions.
"""

from __future__ import annotations

import math

import numpy as np

from binpick.robot.errors import JointLimitViolation, UnreachablePose
from binpick.robot.forward import forward_kinematics
from binpick.robot.parameters import N_JOINTS, ArmParameters, RX60

__all__ = [
    "WRIST_SINGULAR_TOL",
    "inverse_kinematics",
    "inverse_kinematics_all",
    "check_joint_limits",
    "joint_distance",
]

WRIST_SINGULAR_TOL = 1e-10
# A solution may leave a limit by this much (rounding next to singular configurations, where
# joint angles are ill-conditioned) if, clipped onto the limit with the wrist absorbing the change,
# it still reproduces the pose to _CLIP_POSE_TOL; every returned solution lies inside the limits.
_LIMIT_TOL_RAD = 1e-6
_CLIP_POSE_TOL = 1e-8
_REACH_TOL = 1e-12
_ELBOW_SNAP = 2e-15  # on the cosine of the elbow angle: a few ulps, i.e. elbow angles < 6.3e-8 rad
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
        # Snap a (numerically) stretched or folded elbow to exactly straight, so the two
        # coinciding elbow solutions do not split into a pair about 1e-8 rad apart.
        phi = 0.0 if D >= 1.0 - _ELBOW_SNAP else math.pi if D <= -1.0 + _ELBOW_SNAP else math.acos(D)
        for ph in (phi, -phi) if 0.0 < phi < math.pi else (phi,):
            q2 = math.atan2(u, v) - math.atan2(L3 * math.sin(ph), c2 + L3 * math.cos(ph))
            q3 = ph - psi
            out.append((q1, _wrap(q2), _wrap(q3)))
    if not out:
        # Both shoulder solutions fail the same way when a1 = 0; say it once.
        raise UnreachablePose("; ".join(dict.fromkeys(reasons)))
    return out


def _wrist_rotation(R_BF: np.ndarray, q1: float, q2: float, q3: float) -> np.ndarray:
    """R_36 = R_B3^T R_BF, the rotation joints 4..6 must make (R_B3 = Rz(q1) Ry(q2 + q3))."""
    c1, s1 = math.cos(q1), math.sin(q1)
    c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
    R_B3 = np.array([[c1 * c23, -s1, c1 * s23], [s1 * c23, c1, s1 * s23], [-s23, 0.0, c23]])
    return R_B3.T @ R_BF


def _q6_given(M: np.ndarray, q4: float, q5: float) -> float:
    """q6 from Rz(q6) = (Rz(q4) Ry(q5))^T M, consistent with q4, q5 even next to the singularity."""
    c4, s4, c5, s5 = math.cos(q4), math.sin(q4), math.cos(q5), math.sin(q5)
    # Column 0 of Ry(-q5) Rz(-q4) M: rows (c5 c4, c5 s4, -s5) and (-s4, c4, 0).
    m00 = c5 * c4 * M[0, 0] + c5 * s4 * M[1, 0] - s5 * M[2, 0]
    m10 = -s4 * M[0, 0] + c4 * M[1, 0]
    return math.atan2(m10, m00)


def _q4_given(M: np.ndarray, q5: float, q6: float) -> float:
    """q4 from Rz(q4) = M (Ry(q5) Rz(q6))^T."""
    c5, s5, c6, s6 = math.cos(q5), math.sin(q5), math.cos(q6), math.sin(q6)
    # Column 0 of M Rz(-q6) Ry(-q5): (Ry(q5) Rz(q6)) row 0 is (c5 c6, -c5 s6, s5).
    n00 = M[0, 0] * c5 * c6 - M[0, 1] * c5 * s6 + M[0, 2] * s5
    n10 = M[1, 0] * c5 * c6 - M[1, 1] * c5 * s6 + M[1, 2] * s5
    return math.atan2(n10, n00)


def _wrist_solutions(R_BF: np.ndarray, q123, seed: np.ndarray) -> list[tuple[float, float, float]]:
    """Joints 4..6 (wrapped) with R_B3 Rz(q4) Ry(q5) Rz(q6) = R_BF."""
    M = _wrist_rotation(R_BF, *q123)
    s5 = math.hypot(M[0, 2], M[1, 2])
    q5_abs = math.atan2(s5, M[2, 2])
    if s5 < WRIST_SINGULAR_TOL:
        pairs = [(float(seed[3]), q5_abs if M[2, 2] > 0.0 else math.pi)]
    else:
        q4 = math.atan2(M[1, 2], M[0, 2])
        pairs = [(q4, q5_abs), (q4 + math.pi, -q5_abs)]
    return [(_wrap(q4), _wrap(q5), _wrap(_q6_given(M, q4, q5))) for q4, q5 in pairs]


def _nearest_turn(angle: float, ref: float) -> float:
    """angle + k 2 pi nearest ref."""
    return angle + _TWO_PI * round((ref - angle) / _TWO_PI)


def _reconcile_clipped(q: np.ndarray, unclipped: np.ndarray, R_BF: np.ndarray) -> np.ndarray:
    """After clipping a solution onto a limit, let the wrist absorb what it can.

    Clipping (at most the limit tolerance) happens next to singular configurations, where the
    solver splits a rotation between joints 4 and 6 arbitrarily; recomputing the unclipped one of
    the two from the exact wrist rotation keeps FK(IK(X)) = X.
    """
    moved = q != unclipped
    if not moved.any():
        return q
    M = _wrist_rotation(R_BF, q[0], q[1], q[2])
    out = q.copy()
    if moved[5] and not moved[3]:
        out[3] = _nearest_turn(_q4_given(M, q[4], q[5]), q[3])
    else:
        out[5] = _nearest_turn(_q6_given(M, q[3], q[4]), q[5])
    return out


def joint_distance(q_a: np.ndarray, q_b: np.ndarray, params: ArmParameters = RX60) -> np.ndarray:
    """Squared joint distance weighted by each joint's velocity limit (s^2): sum(((qa - qb)/vmax)^2).

    Broadcasts over leading axes; the IK's measure of "closest to the seed".
    """
    vmax = np.asarray(params.velocity_limit_rad_s)
    d = (np.asarray(q_a) - np.asarray(q_b)) / vmax
    return np.sum(d * d, axis=-1)


_SHIFTS = _TWO_PI * np.arange(-2, 3, dtype=float)


def _limit_reason(q: np.ndarray, joints, params: ArmParameters) -> str:
    return ", ".join(
        f"J{j + 1} = {math.degrees(q[j]):.4f} deg outside "
        f"[{math.degrees(params.lower[j]):.2f}, {math.degrees(params.upper[j]):.2f}]"
        for j in joints
    )


def _fit_limits(cands: np.ndarray, seed: np.ndarray, params: ArmParameters, X_BF: np.ndarray):
    """Per solution and joint, the in-range representative q + k 2 pi nearest the seed.

    Returns (fitted (k, 6) with NaN rows for solutions that leave a joint's range, and per failing
    solution its angles and the joints at fault: formatted only if every solution fails, since the
    controller runs this every cycle of a straight-line motion).
    """
    lo, hi = params.lower, params.upper
    vals = cands[:, None, :] + _SHIFTS[None, :, None]  # (k, 5, 6)
    ok = (vals >= lo - _LIMIT_TOL_RAD) & (vals <= hi + _LIMIT_TOL_RAD)
    dist = np.where(ok, np.abs(vals - seed), np.inf)
    pick = np.argmin(dist, axis=1)  # (k, 6)
    picked = np.take_along_axis(vals, pick[:, None, :], axis=1)[:, 0, :]
    fitted = np.clip(picked, lo, hi)
    joint_ok = ok.any(axis=1)
    attention = ~joint_ok.all(axis=1) | (fitted != picked).any(axis=1)
    reasons = []
    for i in np.flatnonzero(attention):
        if not joint_ok[i].all():
            reasons.append((cands[i], np.flatnonzero(~joint_ok[i])))
            fitted[i] = np.nan
            continue
        # Clipped onto a limit: keep it only if the pose stays exact (the wrist absorbed it).
        q = _reconcile_clipped(fitted[i], picked[i], X_BF[:3, :3])
        if (
            np.all(q >= lo)
            and np.all(q <= hi)
            and np.abs(forward_kinematics(q, params) - X_BF).max() <= _CLIP_POSE_TOL
        ):
            fitted[i] = q
        else:
            reasons.append((picked[i], np.flatnonzero(picked[i] != fitted[i])))
            fitted[i] = np.nan
    return fitted, reasons


def _candidates(X_BF, params: ArmParameters, seed: np.ndarray) -> np.ndarray:
    """All geometric solutions (k, 6), wrapped to (-pi, pi]; raises UnreachablePose."""
    X = _validate_pose(X_BF)
    sols = [
        q123 + q456
        for q123 in _arm_solutions(X, params, seed)
        for q456 in _wrist_solutions(X[:3, :3], q123, seed)
    ]
    arr = np.array(sols, dtype=float)
    # The degenerate cases are already listed once; this guards against coincidences anyway.
    diff = np.abs(np.angle(np.exp(1j * (arr[:, None, :] - arr[None, :, :])))).max(axis=-1)
    dup = np.triu(diff <= 1e-9, k=1).any(axis=0)
    return arr[~dup]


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
        return cands
    fitted, reasons = _fit_limits(cands, seed, params, np.asarray(X_BF, dtype=float))
    ok = fitted[~np.isnan(fitted[:, 0])]
    if len(ok) == 0:
        raise JointLimitViolation(
            f"pose is within reach but all {len(cands)} solutions leave the joint limits: "
            + "; ".join(f"solution {i + 1}: {_limit_reason(q, joints, params)}" for i, (q, joints) in enumerate(reasons))
        )
    return ok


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
