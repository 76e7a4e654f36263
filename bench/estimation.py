"""``binpick bench estimation``: per-update time of the online inertial estimation and the stop rule.

What the 2 ms control loop runs every cycle during the transfer motion: the data matrices V (from the
inertial sensors) and Z (encoders through the Kalman filter and the forward kinematics), one update
of the recursive instrumental-variables estimator (10 parameters, or 16 with the sensor offsets),
Eq. (4), and the stop rule (scaled unscented transform of the invariant features + SKLD). Also, once
per part, the pose hypotheses and their scoring. Prints median, p99 and max per call in microseconds
and writes them to a JSON file.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from binpick.cell.gripper import load_gripper
from binpick.dynamics.load_model import data_matrix, phi_from_body, transform_phi, wrench
from binpick.geometry.transforms import inv_X, make_X, rot_x, rot_z
from binpick.robot import tool_motion
from services.estimation.grasp import Bore, GraspType, PartDescription, pose_hypotheses, score_hypotheses
from services.estimation.inertial import (
    EncoderInstrumentSource,
    EncoderKalmanFilter,
    N_PARAMS_WITH_OFFSET,
    RecursiveInstrumentalVariables,
    RecursiveLeastSquares,
    ReferenceFeatures,
    StopRule,
    augment_with_offset,
    data_matrix_from_inertial,
    invariant_features,
    split_offset,
    subtract_gripper,
)

from bench._microbench import report, time_calls

DT_S = 0.002




def _signals(rng, n):
    """A joint trajectory with sinusoids on the hand joints and the exact sensor motion."""
    t = np.arange(n)[:, None] * DT_S
    q0 = np.array([0.0, 0.4, 1.2, 0.0, 0.8, 0.0])
    amp = np.array([0.3, 0.2, 0.25, 0.4, 0.4, 0.5])
    om = 2 * np.pi * np.array([0.3, 0.4, 0.35, 1.3, 1.7, 2.1])
    q = q0 + amp * np.sin(om * t)
    qd = amp * om * np.cos(om * t)
    qdd = -amp * om**2 * np.sin(om * t)
    X_FS = make_X(np.eye(3), np.array([0.0, 0.0, 0.03]))
    motions = [tool_motion(q[k], qd[k], qdd[k], X_FT=X_FS) for k in range(n)]
    phi = phi_from_body(1.2, np.array([0.01, -0.02, 0.08]), np.diag([2e-3, 3e-3, 3.5e-3]))
    y = np.array([wrench(phi, m.a_T, m.g_T, m.w_T, m.alpha_T) for m in motions]) + rng.normal(0, 0.2, (n, 6))
    sf = np.array([m.a_T - m.g_T for m in motions]) + rng.normal(0, 0.5, (n, 3))
    w = np.array([m.w_T for m in motions]) + rng.normal(0, 0.01, (n, 3))
    al = np.array([m.alpha_T for m in motions]) + rng.normal(0, 2.0, (n, 3))
    q_enc = np.round(q / 2e-5) * 2e-5
    return q_enc, X_FS, phi, y, sf, w, al


def _rod() -> PartDescription:
    """A piston-rod-like flat part (for the hypothesis timing): two bores, 1.5 mm samples."""
    step, t = 0.0015, 0.02
    xs = (np.arange(-24, 106) + 0.5) * step
    ys = (np.arange(-24, 24) + 0.5) * step
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    rb, rs = np.hypot(X, Y), np.hypot(X - 0.14, Y)
    keep = ((rb <= 0.035) & (rb >= 0.02)) | ((rs <= 0.018) & (rs >= 0.011)) | (
        (X >= 0) & (X <= 0.14) & (np.abs(Y) <= 0.01) & (rb >= 0.02) & (rs >= 0.011)
    )
    zs = (np.arange(4) + 0.5) / 4 * t - t / 2
    pts = np.array([[x, y, z] for x, y in zip(X[keep], Y[keep]) for z in zs])
    dm = 7850.0 * step * step * t / 4
    c = pts.mean(axis=0)
    d = pts - c
    inertia = dm * (np.sum(d * d) * np.eye(3) - d.T @ d)
    z = np.array([0.0, 0.0, 1.0])
    return PartDescription(
        "rod", dm * len(pts), c, inertia, t,
        (Bore(np.zeros(3), z, 0.04, t), Bore(np.array([0.14, 0, 0]), z, 0.022, t)),
        pts, (np.diag([1.0, -1, -1]),),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench estimation", description=__doc__)
    parser.add_argument("--calls", type=int, default=5000, help="cycles per measurement (default 5000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    parser.add_argument(
        "--out", default="out/bench_estimation.json", help="JSON file to write the figures to"
    )
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    n = args.calls
    q_enc, X_FS, phi, y, sf, w, al = _signals(rng, n)

    V = np.empty((6, 10))
    Va = np.empty((6, N_PARAMS_WITH_OFFSET))
    Za = np.empty((6, N_PARAMS_WITH_OFFSET))
    src = EncoderInstrumentSource(EncoderKalmanFilter(6, DT_S, 2e-5, 1e2, q0_rad=q_enc[0]), X_FS)
    Zs = np.array([src.update(q).copy() for q in q_enc])

    def start(est, aug=False):
        for k in range(50):
            data_matrix_from_inertial(sf[k], w[k], al[k], out=V)
            if aug:
                augment_with_offset(V, out=Va)
                augment_with_offset(Zs[k], out=Za)
                est.update(Va, Za, y[k])
            else:
                est.update(V, Zs[k], y[k])
        assert est.started
        return est

    riv = start(RecursiveInstrumentalVariables(10, weight=np.eye(6) * 25.0))
    riv16 = start(RecursiveInstrumentalVariables(N_PARAMS_WITH_OFFSET, weight=np.eye(6) * 25.0), aug=True)
    rls = RecursiveLeastSquares(10, weight=np.eye(6) * 25.0)
    for k in range(50):
        rls.update(data_matrix_from_inertial(sf[k], w[k], al[k], out=V), y[k])

    def riv_step(k):
        data_matrix_from_inertial(sf[k], w[k], al[k], out=V)
        riv.update(V, Zs[k], y[k])

    def riv16_step(k):
        augment_with_offset(data_matrix_from_inertial(sf[k], w[k], al[k], out=V), out=Va)
        augment_with_offset(Zs[k], out=Za)
        riv16.update(Va, Za, y[k])

    def rls_step(k):
        rls.update(data_matrix_from_inertial(sf[k], w[k], al[k], out=V), y[k])

    src2 = EncoderInstrumentSource(EncoderKalmanFilter(6, DT_S, 2e-5, 1e2, q0_rad=q_enc[0]), X_FS)
    ref = ReferenceFeatures.from_tolerances(
        phi[0], invariant_features(phi)[1:], 0.01 * phi[0], 0.02 * invariant_features(phi)[1:]
    )
    rule = StopRule(ref, StopRule.threshold_for(0.95))
    phi_c, cov_c = riv.phi, riv.covariance
    phi_g = np.zeros(10)

    def stop_step(k):
        rule.update(phi_c, cov_c, cycle=k)

    # The whole cycle: encoders -> Z, inertial sensors -> V, 16-parameter update, Eq. (4), stop rule.
    riv16b = start(RecursiveInstrumentalVariables(N_PARAMS_WITH_OFFSET, weight=np.eye(6) * 25.0), aug=True)
    src3 = EncoderInstrumentSource(EncoderKalmanFilter(6, DT_S, 2e-5, 1e2, q0_rad=q_enc[0]), X_FS)
    rule2 = StopRule(ref, StopRule.threshold_for(0.95))

    def cycle(k):
        Z = src3.update(q_enc[k])
        augment_with_offset(Z, out=Za)
        augment_with_offset(data_matrix_from_inertial(sf[k], w[k], al[k], out=V), out=Va)
        riv16b.update(Va, Za, y[k])
        p, _, c, _ = split_offset(riv16b.phi, riv16b.covariance)
        rule2.update(*subtract_gripper(p, c, phi_g), cycle=k)

    part = _rod()
    gripper = load_gripper("parallel_jaw")
    X_GS = make_X(rot_z(0.5), np.array([0.0, 0.0, -0.12]))
    R_GO = rot_z(0.7) @ rot_x(np.pi)
    X_GO = make_X(R_GO, -R_GO @ np.array([0.14, 0, 0]) + np.array([0, 0, -0.012]))
    phi_S = transform_phi(part.phi_O, inv_X(X_GS) @ X_GO)

    def hypotheses(_):
        score_hypotheses(pose_hypotheses(phi_S, part, X_GS), part, gripper, GraspType.INNER)

    ks = [(k,) for k in range(50, n)]
    results = {
        "data_matrix_V": time_calls(lambda k: data_matrix(sf[k], np.zeros(3), w[k], al[k], out=V), ks),
        "encoder_source_Z (KF + FK + V)": time_calls(lambda k: src2.update(q_enc[k]), ks),
        "riv_update_10 (incl. V)": time_calls(riv_step, ks),
        "riv_update_16_offsets (incl. V)": time_calls(riv16_step, ks),
        "rls_update_10 (incl. V)": time_calls(rls_step, ks),
        "riv_covariance_10": time_calls(lambda k: riv.covariance, ks),
        "stop_rule_update (UT + SKLD)": time_calls(stop_step, ks),
        "full_cycle (Z, V, riv16, Eq.4, stop rule)": time_calls(cycle, ks),
        "hypotheses_and_scoring (once per part)": time_calls(hypotheses, ks[:300]),
    }
    return report("estimation", args.seed, results, args.out, label="step")


if __name__ == "__main__":
    raise SystemExit(main())
