"""``binpick bench estimation``: what the known-part program computes every 2 ms cycle of the
transfer, timed per cycle.

The headline is :meth:`TransferEstimation.cycle`, the call the controller makes each cycle: the
encoders through the Kalman filter and the forward kinematics (the instruments Z), the regressor V
from the JR3's accelerometers and the gyro, the effective weight, the information-form IV on 16
parameters (a 16 x 16 inverse every cycle), Eq. 4, the projection onto the physically consistent
set, and the stop rule (scaled unscented transform of the invariant features + SKLD) with the
piston rod's reference and threshold from config/parts. Its parts are timed on their own as well,
and once per part the grasp pose at the switch (hypotheses, checks, the centre of mass + jaw gap).

The signals: the transfer the program commands (ruckig with the chosen sinusoids on the hand
joints, from above the bin to above the feeder) through the arm's kinematics, a piston rod held in
the nominal inner grasp, white noise at the sensors' datasheet levels, quantised encoders.
Prints median, p99 and max per call in microseconds (wall time; for the whole cycle also the
thread's CPU time, which a shared machine's preemption does not inflate) and writes them to a JSON
file with the machine's load average.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import wrench
from binpick.geometry.transforms import inv_X
from binpick.robot import RX60, tool_motion
from services.estimation.arm import ArmModel
from services.estimation.grasp import NoFeasibleHypothesisError
from services.estimation.config import ControllerConfig
from services.estimation.inertial import StopRule, effective_wrench_covariance, project_to_physical
from services.estimation.known_part.batch_iv import InformationFormIV
from services.estimation.known_part.excitation_choice import make_excitation, sample_transfer
from services.estimation.known_part.grasp_pose import choose_grasp_pose, known_part_description
from services.estimation.known_part.reference import load_reference, load_threshold
from services.estimation.known_part.sensor_noise import SensorNoise
from services.estimation.known_part.transfer_estimation import TransferEstimation
from services.estimation.motion import JointLimits
from services.estimation.sensor_frame import SensorFrame

from bench._microbench import report, time_calls

GAP_REST_M, GAP_HELD_M = 0.004, 0.0275


def commanded_transfer(cell, cfg: ControllerConfig):
    """(q, qd, motions at S, g_B) of the transfer the known-part program commands from above the bin
    to above the feeder (ruckig with the excitation superposed), sampled every cycle; also the
    estimator oracle's motion (tests/estimation/oracle.py)."""
    arm = ArmModel(cell)
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = cell.bin.floor_centre_W + [0.0, 0.0, 0.32]
    q_a = arm.ik_gripper(X, np.array([-0.14, 0.37, 1.82, 0.0, 0.95, 3.0]))
    X[:3, 3] = cell.feeder.X_WF[:3, 3] + [0.0, 0.0, 0.10]
    q_b = arm.ik_gripper(X, q_a)
    exc = make_excitation(cfg.excitation_amplitude_rad, cfg.excitation_base_frequency_hz, cfg.excitation_ramp_s)
    q, qd, qdd, _ = sample_transfer(q_a, q_b, JointLimits.of(arm.params, cfg.limit_scale), exc, cfg.dt_s)
    g_B = cell.X_WB[:3, :3].T @ np.array([0.0, 0.0, -9.81])
    return q, qd, [tool_motion(q[k], qd[k], qdd[k], RX60, X_FT=cell.X_FS, g_B=g_B) for k in range(len(q))], g_B


def _frames(rng, cell, est: TransferEstimation, q, qd, motions, g_B, rest_cycles: int):
    """The rest frames (gripper alone) and the transfer frames (rod held) with sensor noise."""
    n = SensorNoise()
    quantum = 2.0 * np.pi / 2**20
    R_SI = cell.X_SI[:3, :3]
    b = rng.normal(0.0, [1.0, 1.0, 1.0, 0.05, 0.05, 0.05])
    sig_y = np.sqrt(np.diag(n.wrench_cov))

    def frame(k, m, phi, gap):
        y = wrench(phi, m.a_T, m.g_T, m.w_T, m.alpha_T) + b + rng.normal(0.0, sig_y)
        return SensorFrame(k, k * 2_000_000, np.round(q[k] / quantum) * quantum, qd[k], y[:3], y[3:],
                           m.a_T - m.g_T + rng.normal(0.0, n.jr3_accel_sigma_mps2, 3),
                           m.alpha_T + rng.normal(0.0, n.jr3_angaccel_sigma_radps2, 3),
                           R_SI.T @ m.w_T + rng.normal(0.0, n.gyro_sigma_radps, 3), np.zeros(3), gap, False, True)

    m0 = tool_motion(q[0], np.zeros(6), np.zeros(6), RX60, X_FT=cell.X_FS, g_B=g_B)
    rest = [frame(0, m0, cell.phi_gripper_S(GAP_REST_M), GAP_REST_M) for _ in range(rest_cycles)]
    phi_held = cell.phi_gripper_S(GAP_HELD_M) + est.phi_obj_nominal_S
    return rest, [frame(k, motions[k], phi_held, GAP_HELD_M) for k in range(len(q))]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench estimation", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--transfers", type=int, default=8, help="transfers of ~700 cycles each (default 8)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    parser.add_argument("--out", default="out/bench_estimation.json", help="JSON file to write the figures to")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    cell, cfg = load_cell(), ControllerConfig()
    part = known_part_description(cfg.known_part)
    reference = load_reference(cfg.known_part)
    threshold = load_threshold(cfg.known_part) or StopRule.threshold_for(cfg.stop_confidence)
    q, qd, motions, g_B = commanded_transfer(cell, cfg)

    def new_estimation():
        # the program's own construction; no switch, so every cycle of the transfer runs the rule
        return TransferEstimation(cell, part, reference, threshold, cfg.inner_grasp_depth_m, cfg.stop_min_cycles,
                                  switch=False, params=RX60, dt_s=cfg.dt_s, refine=cfg.refine_inner_grasp)

    # wall time per call, and the thread's CPU time (what the call costs when the machine is shared)
    cycle_us, update_us, rule_us, cycle_cpu_us = [], [], [], []
    finals = []
    for _ in range(args.transfers):
        est = new_estimation()
        rest, transfer = _frames(rng, cell, est, q, qd, motions, g_B, cfg.rest_cycles)
        for f in rest:
            est.add_rest(f)
        est.start(transfer[0])
        for f in transfer[1:]:
            c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
            r = est.cycle(f)
            t1, c1 = time.perf_counter_ns(), time.thread_time_ns()
            if r.inertial is not None:  # the settling cycles return early and are left out
                cycle_us.append((t1 - t0) / 1e3)
                cycle_cpu_us.append((c1 - c0) / 1e3)
        finals.append(est.estimator.last)
        # the parts, on a fresh estimation over the same frames
        est2 = new_estimation()
        for f in rest:
            est2.add_rest(f)
        est2.start(transfer[0])
        rule = StopRule(reference, threshold)
        for f in transfer[1:]:
            t0 = time.perf_counter_ns()
            e = est2.estimator.update(f)
            t1 = time.perf_counter_ns()
            if e is None:
                continue
            rule.update(e.phi, e.covariance)
            t2 = time.perf_counter_ns()
            update_us.append((t1 - t0) / 1e3)
            rule_us.append((t2 - t1) / 1e3)

    def stats(us):
        us = np.asarray(us)
        return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max()), "calls": int(us.size)}

    last = finals[-1]
    iv = InformationFormIV(16)
    Va = np.hstack([np.ones((6, 10)), np.eye(6)]) + rng.normal(0.0, 0.1, (6, 16))
    for _ in range(10):
        iv.update(Va + rng.normal(0.0, 0.1, (6, 16)), Va, rng.normal(size=6), np.eye(6))
    n = SensorNoise()
    ks = [(k,) for k in range(2000)]
    ws = rng.normal(0.0, 1.0, (2000, 3))
    phi_tot = cell.phi_gripper_S(GAP_HELD_M) + last.phi
    X_GS = inv_X(cell.X_SG)

    def grasp_pose(_):
        try:
            choose_grasp_pose(last.phi, last.covariance if cfg.refine_inner_grasp else None, part, X_GS,
                              cell.gripper.geometry, GAP_HELD_M, 1.0, bore_sides=est.bore_sides)
        except NoFeasibleHypothesisError:
            pass  # the same work, and the program estimates on
    results = {
        "cycle: TransferEstimation.cycle (Z, V, R_eff, IV 16, Eq. 4, projection, stop rule)": stats(cycle_us),
        "cycle, thread CPU time": stats(cycle_cpu_us),
        "  OnlineInertialEstimator.update (all but the stop rule)": stats(update_us),
        "  StopRule.update (UT + SKLD)": stats(rule_us),
        "  InformationFormIV.update (16 x 16 inverse)": time_calls(lambda k: iv.update(Va, Va, ws[k % 2000].repeat(2), np.eye(6)), ks),
        "  effective_wrench_covariance": time_calls(
            lambda k: effective_wrench_covariance(phi_tot, ws[k], n.wrench_cov, n.jr3_accel_sigma_mps2**2, n.gyro_sigma_radps**2,
                                                  n.jr3_angaccel_sigma_radps2**2), ks),
        "  project_to_physical": time_calls(lambda k: project_to_physical(last.phi_raw), ks),
        "choose_grasp_pose (once per part, at the switch)": time_calls(grasp_pose, ks[:200]),
    }
    return report("estimation", args.seed, results, args.out, label="per call")


if __name__ == "__main__":
    raise SystemExit(main())
