"""``binpick experiment piston-rods``: the paper's Sec. IV-B in the emulator.

Each trial: a fresh emulator (seeded calibration errors, flexible joints, sensor noise and bias on)
with one piston rod lying flat in the bin at a seeded random pose (position, yaw, manufacturing mass
spread); the controller's known-part program grasps it through vision (inner grasp in the big bore),
estimates the grasp pose during the transfer, switches to the place trajectory and places the rod on
the feeder's pins. Judged from ground truth here only (never by the service): the angle error about
the approach axis at the switch (modulo the rod's symmetry), mass and centre-of-mass errors, the time
from grasp to switch, transfer times, and whether the rod came to rest seated on the feeder.

Both grasp-pose methods are judged on the same estimate at the switch: the paper's principal-axes
hypothesis (Eq. 5-6, the best-scored survivor: ``angle_error_deg_mean_principal_axes``) and the
centre of mass + jaw gap pose (``angle_error_deg_mean_com_gap``); ``angle_error_deg_mean`` is the
one the placement used (``placement_method``, read from the chosen hypothesis). Every published
inertial estimate is checked on its pseudo-inertia: ``physically_inconsistent_used`` counts those
that are not a rigid body (the estimator projects, so 0), ``raw_estimates_inconsistent`` the raw IV
estimates that were not, ``estimates_projected`` the projections. The JSON is rewritten after each
trial (``complete``: false until the last).

Transfer time without excitation: the time-optimal (ruckig, same limits) motion from the transfer's
start to the same pre-place pose, planned offline; with excitation and no switch: the superposed
transfer's planned duration; actual: transfer start to arrival at the pre-place pose.

``--make-reference`` runs dedicated estimation runs instead (the same program with the stop rule off:
the transfer plus an estimation step, then the reject place) and writes
config/parts/piston_rod_reference.json: f_Q from CAD, Sigma_fQ the mean feature covariance the
estimator reaches 1.2 s into the transfer, the threshold the 90 % quantile of the runs' smallest
J_KL before 1.4 s (see :func:`make_reference`). Pass the same ``--set`` overrides as the trials.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # depth frames render on the CPU through Mesa

import numpy as np

from binpick.cell.cell import load_cell
from binpick.cell.parts import load_part
from binpick.geometry.transforms import inv_X
from experiments.frozen import freeze, service_models
from experiments.inproc_cell import InProcessCell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.inertial import invariant_features, is_physically_consistent
from services.estimation.known_part.excitation_choice import make_excitation
from services.estimation.known_part.grasp_pose import known_part_description
from services.estimation.known_part.reference import load_threshold, reference_path, save_reference
from services.estimation.inertial import StopRule
from services.estimation.motion import JointLimits, JointMotion
from services.estimation.programs.known_parts import known_parts
from services.vision.engine import VisionEngine
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.parts import catalogue
from sim.scenes import Q_PARK_RAD, pose_change

PART = "piston_rod"
EMULATOR_CONFIG = EmulatorConfig(depth=False)  # the trials render no depth: one rod, its pose from the scene


class RecordingController:
    """The controller with every ControlOutput's estimates kept (what the service would publish)."""

    def __init__(self, ctl: Controller):
        self._ctl = ctl
        self.inertial: list[tuple[int, int, object]] = []   # (stamp_ns, step, InertialEstimateOut)
        self.grasp_pose = None
        self.place_pose = None
        self.commanded: dict[str, np.ndarray] = {}
        self._stamp = 0

    def __getattr__(self, name):
        return getattr(self._ctl, name)

    def on_frame(self, frame):
        out = self._ctl.on_frame(frame)
        if out.inertial is not None:
            self.inertial.append((frame.stamp_ns, frame.step, out.inertial))
        if out.grasp_pose is not None:
            self.grasp_pose = (frame.stamp_ns, out.grasp_pose)
        if out.place_pose_W is not None:
            self.place_pose = out.place_pose_W
        for e in out.events:
            key = f"{e.phase}:{e.edge}"
            if key not in self.commanded:
                self.commanded[key] = out.position_rad.copy()
        return out


def rod_in_bin(seed: int, cell) -> object:
    """One rod flat in the bin at a seeded random pose (up or down side), with a mass spread."""
    rng = np.random.default_rng([seed, 11])
    cad = load_part(PART)
    yaw = rng.uniform(-np.pi, np.pi)
    X = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    if rng.random() < 0.5:
        R = R @ np.diag([1.0, -1.0, -1.0])
    X[:3, :3] = R
    half = 0.5 * cell.bin.inner_size_m - 0.11
    p_com = cell.bin.floor_centre_W + np.r_[rng.uniform(-half, half), 0.0105]
    # place by the COM so the rod stays well inside the walls
    X[:3, 3] = p_com - R @ np.asarray(cad.p_OC)
    X[2, 3] = p_com[2]
    return catalogue.piston_rod("rod", cad, 1.0 + rng.normal(0.0, cad.tolerances.mass_rel_std)).with_pose(X)


def seated(X_WO: np.ndarray, X_WF: np.ndarray, tol_m: float = 0.002, tol_deg: float = 2.0) -> tuple[bool, float, float]:
    """Is the rod at X_WF (or its Rot(x, pi) twin)? (seated, position error m, angle error deg)."""
    best = (np.inf, np.inf)
    for R in (np.eye(3), np.diag([1.0, -1.0, -1.0])):
        X = X_WO.copy()
        X[:3, :3] = X_WO[:3, :3] @ R
        dp, da = pose_change(X_WF, X)
        best = min(best, (dp, da), key=lambda t: t[1] + 1e3 * t[0])
    return bool(best[0] < tol_m and best[1] < tol_deg), float(best[0]), float(best[1])


def yaw_error_deg(X_GO_est: np.ndarray, X_GO_true: np.ndarray) -> float:
    """Error of the rod's angle about the approach axis z_G: the direction of x_O (big end to small
    end) in G's x-y plane; the rod's symmetry Rot(x, pi) leaves x_O unchanged."""
    a = np.arctan2(X_GO_est[1, 0], X_GO_est[0, 0]) - np.arctan2(X_GO_true[1, 0], X_GO_true[0, 0])
    return float(np.rad2deg(np.angle(np.exp(1j * a))))


def grasp_pose_methods(gp, X_GO_true: np.ndarray) -> dict:
    """Both grasp-pose methods of the switch, side by side, from the published hypotheses: the
    paper's principal-axes hypothesis (Eq. 5-6, the best-scored survivor, the one marked "refined")
    and the centre of mass + jaw gap pose (:mod:`services.estimation.known_part.inner_grasp_gap`,
    label "+com+gap"); which one the placement used is read from the chosen hypothesis' label."""
    out: dict = {}
    chosen = gp.hypotheses[gp.chosen]
    out["placement_method"] = "com_gap" if chosen.label.endswith("+com+gap") else "principal_axes"
    eq6 = [h for h in gp.hypotheses if h.reject_reason.startswith("refined")]
    if eq6:
        out["yaw_error_principal_axes_deg"] = yaw_error_deg(eq6[0].X_GO, X_GO_true)
    elif out["placement_method"] == "principal_axes":
        out["yaw_error_principal_axes_deg"] = yaw_error_deg(chosen.X_GO, X_GO_true)
    com_gap = [h for h in gp.hypotheses if h.label.endswith("+com+gap")]
    if com_gap:
        out["yaw_error_com_gap_deg"] = yaw_error_deg(com_gap[0].X_GO, X_GO_true)
    return out


def consistency_counts(estimates: list) -> dict:
    """Of the published inertial estimates (each one feeds the stop rule's features; the switch's
    also the hypotheses and the arm's payload): how many the estimator projected, how many of its
    raw estimates were physically inconsistent, and how many inconsistent ones were published (and
    so used), each checked here on the pseudo-inertia independently of the projection's flag."""
    return {
        "estimates_published": len(estimates),
        "estimates_projected": int(sum(bool(e.projected) for e in estimates)),
        "raw_estimates_inconsistent": int(sum(e.phi_raw is not None and not is_physically_consistent(e.phi_raw) for e in estimates)),
        "physically_inconsistent_used": int(sum(not is_physically_consistent(e.phi) for e in estimates)),
    }


def run_trial(seed: int, config: ControllerConfig, emu_config: EmulatorConfig, max_sim_s: float = 40.0) -> dict:
    config = replace(config, max_attempts=1)  # one rod per trial
    cell = load_cell()
    emu = CellEmulator(replace(emu_config, seed=seed), parts=(rod_in_bin(seed, cell),), q_init_rad=np.array(Q_PARK_RAD), depth="off")
    arm = ArmModel(cell)
    rec = RecordingController(Controller(arm, config, known_parts, lockstep=True))
    engine = VisionEngine(cell, cell.gripper.geometry, n_frames=config.vision_frames, seed=seed)
    truth_at: dict[str, object] = {}
    steps: dict[str, int] = {}

    def on_step(out, events):
        for e in events:
            key = f"{e.phase}:{e.edge}"
            if key not in steps:
                steps[key] = out.stamp_ns
                truth_at[key] = out.truth
            if e.phase == "switch":
                truth_at["switch_detail"] = e.detail

    sim = InProcessCell(emu, rec, engine, on_step=on_step, drain_s=1.0)
    t0 = time.perf_counter()
    log = sim.run(max_sim_s)
    wall = time.perf_counter() - t0
    final = emu.last_output.truth
    sim.close()
    result: dict = {"seed": seed, "finish": log.finish_reason, "wall_s": wall, "sim_s": log.steps * 0.002,
                    "commands_refused": log.commands_refused,
                    "attempts": [e.detail for _, e in log.events if e.phase == "attempt" and e.edge == "end"]}
    ok, dp, da = seated(final.X_WO["rod"], cell.feeder.X_WF)
    result.update(seated=ok, seat_position_error_mm=dp * 1e3, seat_angle_error_deg=da)
    result["skld"] = [[(s - rec.inertial[0][0]) * 1e-9, float(i.skld)] for s, _, i in rec.inertial] if rec.inertial else []
    result["switched"] = "switch:instant" in steps
    result["threshold"] = load_threshold(PART) or StopRule.threshold_for(config.stop_confidence)
    if result["switched"]:
        t_sw = truth_at["switch:instant"]
        _, gp = rec.grasp_pose
        X_GO = gp.hypotheses[gp.chosen].X_GO
        switch_estimate = [i for _, _, i in rec.inertial][-1]
        phi = switch_estimate.phi
        result["switch_estimate_projected"] = bool(switch_estimate.projected)
        # the estimate of the switch cycle is the last one published
        result["yaw_error_deg"] = yaw_error_deg(X_GO, t_sw.X_GO)
        result.update(grasp_pose_methods(gp, t_sw.X_GO))
        result["position_error_mm"] = float(np.linalg.norm(X_GO[:3, 3] - t_sw.X_GO[:3, 3]) * 1e3)
        result["position_error_G_mm"] = ((X_GO[:3, 3] - t_sw.X_GO[:3, 3]) * 1e3).tolist()
        result["tilt_true_deg"] = float(np.degrees(np.arccos(min(1.0, abs(t_sw.X_GO[2, 2])))))
        m_true = float(t_sw.phi_S[0])
        result["mass_error_rel"] = float((phi[0] - m_true) / m_true)
        result["com_error_mm"] = float(np.linalg.norm(phi[1:4] / phi[0] - t_sw.phi_S[1:4] / m_true) * 1e3)
        result["grasp_to_switch_s"] = (steps["switch:instant"] - steps["grasp:end"]) * 1e-9
        result["transfer_start_to_switch_s"] = (steps["switch:instant"] - steps["transfer:start"]) * 1e-9
        result["switch_detail"] = truth_at["switch_detail"]
        result["hypotheses"] = [(h.label, h.score, h.reject_reason) for h in gp.hypotheses]
    result.update(consistency_counts([i for _, _, i in rec.inertial]))
    result["controller_counters"] = dict(rec.counters)
    if "transfer:end" in steps and "transfer:start" in steps:
        result["transfer_s"] = (steps["transfer:end"] - steps["transfer:start"]) * 1e-9
        q_a = rec.commanded["transfer:start"]
        q_b = rec.commanded["transfer:end"]
        limits = JointLimits.of(arm.params, config.limit_scale)
        jm = JointMotion(q_a, limits, config.dt_s)
        result["transfer_plain_s"] = jm.plan_duration_s(q_a, q_b)
        exc = make_excitation(config.excitation_amplitude_rad, config.excitation_base_frequency_hz, config.excitation_ramp_s)
        jm.set_limits(limits.reduced(*exc.peaks()))
        result["transfer_excited_planned_s"] = jm.plan_duration_s(q_a, q_b)
    return result


def config_parts(args: argparse.Namespace) -> dict:
    """What the run's figures depend on, as ``freeze`` hashes it (``binpick report`` hashes the same, without a run):
    the settings, the part's reference features, and the trial count and first seed."""
    ref = reference_path(PART)
    return dict(controller=ControllerConfig.load(None, args.set), emulator=emulator_config(args).to_dict(),
                reference_sha256=hashlib.sha256(ref.read_bytes()).hexdigest() if ref.exists() else None,
                scene="one piston rod flat in the bin at a seeded random pose", trials=args.trials, seed=args.seed,
                **service_models())


def make_reference(runs: int, seed: int, config: ControllerConfig, emu_config: EmulatorConfig, argv: list[str],
                   t_ref_s: float = 1.2, window_end_s: float = 1.4, confidence: float = 0.9,
                   max_mass_error: float = 0.1) -> int:
    """Dedicated runs (stop rule off, the same program and motion): Sigma_fQ = the mean of the
    estimator's feature covariance ``t_ref_s`` after the transfer start (the precision the rule
    waits for); the threshold such that the rule would have fired, in ``confidence`` of these runs of
    the right part, between the earliest cycle it may (``stop_min_cycles``) and ``window_end_s``
    (before the transfer ends): the ``confidence`` quantile of each run's smallest J_KL in that window.
    f_Q from CAD. A run whose mass estimate lies more than ``max_mass_error`` off the CAD mass is left
    out (a failed grasp, not the estimator's precision). The runs' estimates carry what the emulator's calibration errors, the arm's
    oscillation and the part tolerances leave in them, so the threshold sits above 2 chi2_4."""
    from services.estimation.inertial import symmetric_kl_divergence

    cfg = replace(config, stop_rule=False, max_estimation_steps=1, estimation_step_s=1.0, max_attempts=1)
    part = known_part_description(PART)
    f_cad = invariant_features(part.phi_O)
    series = []
    t_min_s = config.stop_min_cycles * config.dt_s
    for k in range(runs):
        r_seed = seed + k
        cell = load_cell()
        emu = CellEmulator(replace(emu_config, seed=r_seed), parts=(rod_in_bin(r_seed, cell),), q_init_rad=np.array(Q_PARK_RAD), depth="off")
        rec = RecordingController(Controller(ArmModel(cell), cfg, known_parts, lockstep=True))
        sim = InProcessCell(emu, rec, VisionEngine(cell, cell.gripper.geometry, seed=r_seed), drain_s=0.0)
        sim.run(40.0)
        sim.close()
        if not rec.inertial:
            print(f"run {k} (seed {r_seed}): no estimate", file=sys.stderr)
            continue
        t0 = rec.inertial[0][0]
        run = [((st - t0) * 1e-9, e.features, e.feature_covariance) for st, _, e in rec.inertial
               if np.all(np.isfinite(e.feature_covariance)) and (st - t0) * 1e-9 <= window_end_s + 0.1]
        at = [r for r in run if abs(r[0] - t_ref_s) < 0.0011]
        if not at:
            print(f"run {k} (seed {r_seed}): no feature covariance at {t_ref_s} s", file=sys.stderr)
            continue
        _, f, c = at[0]
        print(f"run {k} (seed {r_seed}): f = {np.array2string(f, precision=6)}, std {np.array2string(np.sqrt(np.diag(c)), precision=6)}")
        mass_error = abs(f[0] / f_cad[0] - 1.0)
        if mass_error > max_mass_error:
            # not a sample of the estimator's precision but a failed grasp (a second part, a rod
            # hanging on a jaw): its covariance would swamp the mean
            print(f"run {k} (seed {r_seed}): left out, mass {100 * mass_error:.0f} % off the CAD value", file=sys.stderr)
            continue
        series.append(run)
    cov = np.mean([next(c for t, _, c in run if abs(t - t_ref_s) < 0.0011) for run in series], axis=0)
    cov_inv = np.linalg.inv(cov)
    J_min = []
    for run in series:
        J = [symmetric_kl_divergence(f, c, f_cad, cov, cov_inv) for t, f, c in run if t_min_s <= t <= window_end_s]
        J_min.append(float(np.min(J)) if J else float("inf"))
    J_min = np.array(J_min)
    threshold = float(np.quantile(J_min, confidence))
    meta = {"command": "python -m experiments.piston_rods " + " ".join(argv), "runs": len(series),
            "method": f"dedicated estimation runs in the emulator (known-parts program, stop rule off); cov = mean of the "
                      f"estimator's feature covariance {t_ref_s} s after the transfer start; threshold = {confidence:.0%} quantile "
                      f"of the runs' smallest J_KL between {t_min_s:.2f} s and {window_end_s:.2f} s",
            "t_ref_s": t_ref_s, "window_s": [t_min_s, window_end_s], "threshold": threshold, "J_min_of_runs": J_min.tolist(),
            "features_at_t_ref": [next(f for t, f, _ in run if abs(t - t_ref_s) < 0.0011).tolist() for run in series],
            "controller_overrides": [a for a in argv if "=" in a], "emulator_config_hash": emu_config.config_hash(),
            "runs_left_out": runs - len(series), "max_mass_error": max_mass_error}
    path = save_reference(PART, f_cad, cov, meta)
    print(f"wrote {path}: f_CAD {f_cad}, std {np.sqrt(np.diag(cov))}, threshold {threshold:.2f} (smallest J of the runs {np.round(np.sort(J_min), 1)})")
    return 0


def plots(results: list[dict], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    trial = next((r for r in results if r.get("switched") and r["skld"]), None)
    if trial is not None:
        t, j = np.array(trial["skld"]).T
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.semilogy(t, np.where(np.isfinite(j), j, np.nan))
        ax.axhline(trial["threshold"], color="r", ls="--", label=f"threshold {trial['threshold']:.1f}")
        ax.set_xlabel("time since the transfer start (s)")
        ax.set_ylabel("SKLD J_KL")
        ax.set_title(f"trial seed {trial['seed']}: switch at {trial['transfer_start_to_switch_s']:.3f} s")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "skld_trial.png", dpi=110)
        plt.close(fig)
        files.append(str(out / "skld_trial.png"))
    errs = [r["yaw_error_deg"] for r in results if "yaw_error_deg" in r]
    if errs:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.hist(errs, bins=20)
        ax.set_xlabel("angle error about the approach axis (deg)")
        ax.set_ylabel("trials")
        ax.set_title(f"{len(errs)} trials, mean |error| {np.mean(np.abs(errs)):.2f} deg")
        fig.tight_layout()
        fig.savefig(out / "angle_error_hist.png", dpi=110)
        plt.close(fig)
        files.append(str(out / "angle_error_hist.png"))
    return files


def summarise(results: list[dict]) -> dict:
    sw = [r for r in results if r.get("switched")]

    def stat(key, f=lambda x: x):
        v = np.array([f(r[key]) for r in results if key in r], float)
        return {"mean": float(v.mean()), "median": float(np.median(v)), "max": float(v.max()), "n": int(v.size)} if v.size else None

    # transfer times of the trials that switched (a rejected part's transfer ends at the reject place)
    timed = [r for r in sw if "transfer_plain_s" in r]
    plain = np.array([r["transfer_plain_s"] for r in timed])
    actual = np.array([r["transfer_s"] for r in timed])
    excited = np.array([r["transfer_excited_planned_s"] for r in timed])
    outcomes: dict[str, int] = {}
    for r in results:
        for a in r["attempts"] or ["no attempt"]:
            outcomes[a] = outcomes.get(a, 0) + 1
    def mean_abs(key, scale=1.0):
        v = [abs(r[key]) * scale for r in results if key in r]
        return float(np.mean(v)) if v else None

    methods = sorted({r["placement_method"] for r in sw if "placement_method" in r})
    return {
        "trials": len(results),
        "switched": len(sw),
        "rejected": int(sum(a.startswith("rejected") for r in results for a in r["attempts"])),
        # the angle about the approach axis at the switch, both methods from the same estimate
        "placement_method": methods[0] if len(methods) == 1 else methods,
        "angle_error_deg_mean": mean_abs("yaw_error_deg"),
        "angle_error_deg_mean_com_gap": mean_abs("yaw_error_com_gap_deg"),
        "angle_error_deg_mean_principal_axes": mean_abs("yaw_error_principal_axes_deg"),
        "angle_error_deg_max_com_gap": max((abs(r["yaw_error_com_gap_deg"]) for r in results if "yaw_error_com_gap_deg" in r), default=None),
        "angle_error_deg_max_principal_axes": max((abs(r["yaw_error_principal_axes_deg"]) for r in results if "yaw_error_principal_axes_deg" in r), default=None),
        "mass_error_pct_mean": mean_abs("mass_error_rel", 100.0),
        "com_error_mm_mean": mean_abs("com_error_mm"),
        "estimates_published": int(sum(r["estimates_published"] for r in results)),
        "estimates_projected": int(sum(r["estimates_projected"] for r in results)),
        "raw_estimates_inconsistent": int(sum(r["raw_estimates_inconsistent"] for r in results)),
        "physically_inconsistent_used": int(sum(r["physically_inconsistent_used"] for r in results)),
        "switch_estimates_projected": int(sum(bool(r.get("switch_estimate_projected")) for r in sw)),
        "seated": int(sum(r["seated"] for r in results)),
        "abs_angle_error_deg": stat("yaw_error_deg", abs),
        "abs_angle_error_principal_axes_deg": stat("yaw_error_principal_axes_deg", abs),
        "abs_angle_error_com_gap_deg": stat("yaw_error_com_gap_deg", abs),
        "abs_mass_error_rel": stat("mass_error_rel", abs),
        "com_error_mm": stat("com_error_mm"),
        "grasp_position_error_mm": stat("position_error_mm"),
        "grasp_to_switch_s": stat("grasp_to_switch_s"),
        "transfer_start_to_switch_s": stat("transfer_start_to_switch_s"),
        "transfer_s_actual": {"mean": float(actual.mean()), "median": float(np.median(actual)), "n": int(actual.size)} if actual.size else None,
        "outcomes": outcomes,
        "transfer_s_without_excitation": float(plain.mean()) if plain.size else None,
        "transfer_s_with_excitation_no_switch": float(excited.mean()) if excited.size else None,
        "transfer_increase_actual": float(actual.mean() / plain.mean() - 1) if plain.size else None,
        "transfer_increase_without_switch": float(excited.mean() / plain.mean() - 1) if plain.size else None,
        "finish_reasons": sorted({r["finish"] for r in results}),
        "commands_refused": int(sum(r["commands_refused"] for r in results)),
    }


def write_report(out: Path, digest: str, argv: list[str], frozen: dict, results: list[dict], files: list[str],
                 complete: bool, emulator_perturbed: bool) -> None:
    report = {"config_hash": digest, "command": "binpick experiment piston-rods " + " ".join(argv), "complete": complete,
              "emulator_perturbed": emulator_perturbed,
              "trials_done": len(results), "summary": summarise(results), "frozen_config": frozen, "trials": results,
              "plots": files}
    with open(out / "piston_rods.json", "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1, default=float)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick experiment piston-rods", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first trial (trial k uses seed + k)")
    parser.add_argument("--out", default="out/piston_rods", help="folder for the JSON and PNG files")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="controller setting override")
    parser.add_argument("--make-reference", type=int, metavar="RUNS", default=0,
                        help="instead: RUNS dedicated estimation runs -> config/parts/piston_rod_reference.json")
    parser.add_argument("--ideal-cell", action="store_true", help="the emulator without its calibration-sized errors (truth = the cell file)")
    return parser


def emulator_config(args: argparse.Namespace) -> EmulatorConfig:
    """The trials render no depth (one rod, its pose from the scene); --ideal-cell: no perturbation."""
    return replace(EMULATOR_CONFIG, perfect_calibration=bool(getattr(args, "ideal_cell", False)))


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    config = ControllerConfig.load(None, args.set)
    emu_config = emulator_config(args)
    if args.make_reference:
        return make_reference(args.make_reference, args.seed, config, emu_config, argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    frozen, digest = freeze(**config_parts(args))
    results = []
    for k in range(args.trials):
        r = run_trial(args.seed + k, config, emu_config)
        results.append(r)
        print(f"trial {k + 1}/{args.trials} seed {r['seed']}: {r['attempts']} seated={r['seated']} "
              f"yaw err {r.get('yaw_error_deg', float('nan')):+.2f} deg, mass err {100 * r.get('mass_error_rel', float('nan')):+.2f} %, "
              f"switch {r.get('transfer_start_to_switch_s', float('nan')):.3f} s after the transfer start, "
              f"transfer {r.get('transfer_s', float('nan')):.3f} s (plain {r.get('transfer_plain_s', float('nan')):.3f} s), "
              f"wall {r['wall_s']:.1f} s", flush=True)
        # after every trial, so a run stopped early leaves the trials it finished, marked partial
        write_report(out, digest, argv, frozen, results, [], complete=k + 1 == args.trials, emulator_perturbed=emu_config.perturbed)
    summary = summarise(results)
    files = plots(results, out)
    write_report(out, digest, argv, frozen, results, files, complete=True, emulator_perturbed=emu_config.perturbed)
    s = summary
    print(f"\npiston rods, {s['trials']} trials, configuration hash {digest}{'' if emu_config.perturbed else ', ideal cell'}")
    print(f"  switched {s['switched']}, seated in the feeder (ground truth) {s['seated']}/{s['trials']}; outcomes {s['outcomes']}")
    if s["abs_angle_error_deg"]:
        print(f"  mean |angle error| about the approach axis {s['abs_angle_error_deg']['mean']:.2f} deg (max {s['abs_angle_error_deg']['max']:.2f}), "
              f"the placement's method ({s['placement_method']}); paper 2.7 deg")
        for name, key in (("centre of mass + jaw gap", "com_gap"), ("principal axes (Eq. 5-6)", "principal_axes")):
            if s[f"angle_error_deg_mean_{key}"] is not None:
                print(f"    {name}: angle_error_deg_mean_{key} {s[f'angle_error_deg_mean_{key}']:.2f} deg (max {s[f'angle_error_deg_max_{key}']:.2f})")
        print(f"  mean |mass error| {s['mass_error_pct_mean']:.2f} %, mean centre-of-mass error {s['com_error_mm_mean']:.2f} mm")
        print(f"  grasp to switch {s['grasp_to_switch_s']['mean']:.3f} s (transfer start to switch {s['transfer_start_to_switch_s']['mean']:.3f} s)")
    print(f"  rejected {s['rejected']}; inertial estimates published {s['estimates_published']}, raw ones physically inconsistent "
          f"{s['raw_estimates_inconsistent']}, projected {s['estimates_projected']} (at the switch {s['switch_estimates_projected']}), "
          f"physically_inconsistent_used {s['physically_inconsistent_used']}")
    if s["transfer_s_without_excitation"]:
        print(f"  transfer time: without excitation {s['transfer_s_without_excitation']:.3f} s, with excitation and no switch "
              f"{s['transfer_s_with_excitation_no_switch']:.3f} s ({100 * s['transfer_increase_without_switch']:+.1f} %), "
              f"actual with the switch {s['transfer_s_actual']['mean']:.3f} s ({100 * s['transfer_increase_actual']:+.1f} %); paper about +20 % "
              f"(trials that switched)")
    print(f"  wrote {out / 'piston_rods.json'} and {', '.join(files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
