"""``binpick experiment piston-rods``: the paper's Sec. IV-B in the emulator, from full bins.

Each bin: a fresh emulator (seeded calibration errors, flexible joints, sensor noise and bias on)
with a pile of ``--rods`` piston rods poured into the bin (the paper's Fig. 8(a); manufacturing mass
spread per rod). The controller's known-part program picks rod after rod until the bin is empty or
it finds nothing it can grasp: vision's inner grasp in a bore, the grasp pose estimated from the
inertial parameters during the transfer, the switch to the place trajectory, the rod onto the
feeder's pins; the feeder's shuttle carries a rod away once it has rested there for a second
(:mod:`sim.feeder_shuttle`), so the next one finds the pins free. Bins run until ``--picks`` rods
have been lifted out (every bin that is started is finished).

A **pick** is a rod lifted out of the bin (the transfer started). Judged per pick from ground truth
here only (never by the service): seated (the rod's pose when the shuttle took it within 2 mm and
2 deg of the true feeder pose, up to the rod's symmetry), the angle error about the approach axis at
the switch (both grasp-pose methods on the same estimate: the paper's principal-axes hypothesis,
Eq. 5-6, ``angle_error_deg_mean_principal_axes``, and the centre of mass + jaw gap pose,
``angle_error_deg_mean_com_gap``; ``angle_error_deg_mean`` is the one the placement used), mass and
centre-of-mass errors, the time from grasp to switch, and the transfer: from its start to the arrival
at the pre-place pose (or, for a rod that goes to the reject place, to the end of the last estimation
step), against the time-optimal motion (ruckig, the same limits) between the same two joint
positions, planned offline; ``transfer_increase_pct_all`` averages over all picks, rejected and
re-estimated ones included. Every published inertial estimate is checked on its pseudo-inertia:
``physically_inconsistent_used`` counts those that are not a rigid body (the estimator projects, so
0), ``raw_estimates_inconsistent`` the raw IV estimates that were not. Attempts that lifted nothing
(an empty grasp, a collision) are counted per bin, with where each bin ended and the rods it left.
The JSON is rewritten after each bin (``complete``: false until the last).

``--make-reference`` runs dedicated estimation runs instead, one rod alone in the bin per run (the
same program with the stop rule off: the transfer plus an estimation step, then the reject place) and
writes config/parts/piston_rod_reference.json: f_Q from CAD, Sigma_fQ the mean feature covariance the
estimator reaches 1.2 s into the transfer, the threshold the 90 % quantile of the runs' smallest
J_KL before 1.4 s (see :func:`make_reference`). Pass the same ``--set`` overrides as the bins.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # depth frames render on the CPU through Mesa

import numpy as np

from binpick.cell.cell import load_cell
from binpick.cell.parts import load_part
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
from sim import scenarios
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.parts import catalogue
from sim.scenes import Q_PARK_RAD, pose_change

PART = "piston_rod"
# the emulator renders no depth itself: the in-process cell renders the frames vision waits for
EMULATOR_CONFIG = EmulatorConfig(depth=False)
FEEDER_DWELL_S = 1.0      # the shuttle takes a rod that has rested on the feeder this long
MAX_SIM_S_PER_ROD = 60.0  # a bin's sim-time limit, per rod poured in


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


def tilt_in_jaws_deg(X_GO: np.ndarray) -> float:
    """Angle (deg) between the rod's bore axis z_O and the jaws' axis z_G (0: held square)."""
    return float(np.degrees(np.arccos(min(1.0, abs(X_GO[2, 2])))))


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


class PickLog:
    """The controller's outputs and the emulator's truth of one bin, cut into attempts: per attempt
    the events' first stamps, commanded positions and truth, the inertial estimates published, the
    grasp pose of the switch and the rod held when the transfer started. Wraps the controller (its
    ``on_frame``) and observes the steps (``on_step``, the in-process cell's hook)."""

    def __init__(self, ctl: Controller):
        self._ctl = ctl
        self.attempts: list[dict] = []

    def __getattr__(self, name):
        return getattr(self._ctl, name)

    def on_frame(self, frame):
        out = self._ctl.on_frame(frame)
        for e in out.events:
            if (e.phase, e.edge) == ("attempt", "start"):
                self.attempts.append({"steps": {}, "commanded": {}, "truth": {}, "inertial": [], "grasp_pose": None, "end": None,
                                      "estimation_steps": 0})
            if not self.attempts:
                continue
            cur = self.attempts[-1]
            key = f"{e.phase}:{e.edge}"
            cur["commanded"].setdefault(key, out.position_rad.copy())
            if (e.phase, e.edge) == ("attempt", "end"):
                cur["end"] = e.detail
            if e.phase == "switch":
                cur["switch_detail"] = e.detail
            if e.phase in ("seat_search", "insert"):
                cur[e.phase] = e.detail
            if (e.phase, e.edge) == ("estimation_step", "start"):
                cur["estimation_steps"] += 1
            if (e.phase, e.edge) == ("depart", "start"):
                cur["jaw_gap_m"] = float(frame.gripper_width_m)
        if self.attempts:
            cur = self.attempts[-1]
            if out.inertial is not None:
                cur["inertial"].append((frame.stamp_ns, out.inertial))
            if out.grasp_pose is not None:
                cur["grasp_pose"] = out.grasp_pose
        return out

    def on_step(self, out, events) -> None:
        if not self.attempts:
            return
        cur = self.attempts[-1]
        for e in events:
            key = f"{e.phase}:{e.edge}"
            if key not in cur["steps"]:
                cur["steps"][key] = out.stamp_ns
                cur["truth"][key] = out.truth
                if key == "transfer:start":
                    cur["rod"] = out.truth.grasped


def pick_record(attempt: dict, arm: ArmModel, config: ControllerConfig, X_WF_true: np.ndarray, taken: dict) -> dict:
    """One pick (an attempt whose transfer started) judged from ground truth."""
    steps, truth, commanded = attempt["steps"], attempt["truth"], attempt["commanded"]
    rod = attempt.get("rod") or ""
    r: dict = {"rod": rod, "outcome": attempt["end"] or "unfinished", "switched": "switch:instant" in steps}
    # only a pick that placed its rod: a rod one pick rejected and a later one took again (bin 1006
    # of 7c2f573's row) and seated counts once
    if rod in taken and r["outcome"].startswith("placed"):
        ok, dp, da = seated(taken[rod], X_WF_true)
        r.update(seated=ok, seat_position_error_mm=dp * 1e3, seat_angle_error_deg=da, taken_by_feeder=True)
    else:
        r.update(seated=False, taken_by_feeder=False)
    inertial = [i for _, i in attempt["inertial"]]
    if inertial:
        t0 = attempt["inertial"][0][0]
        r["skld"] = [[(st - t0) * 1e-9, float(i.skld)] for st, i in attempt["inertial"]]
    if r["switched"] and attempt["grasp_pose"] is not None and truth["switch:instant"].X_GO is not None:
        t_sw = truth["switch:instant"]
        gp = attempt["grasp_pose"]
        X_GO = gp.hypotheses[gp.chosen].X_GO
        phi = inertial[-1].phi  # the estimate of the switch cycle is the last one published
        r["switch_estimate_projected"] = bool(inertial[-1].projected)
        r["yaw_error_deg"] = yaw_error_deg(X_GO, t_sw.X_GO)
        r.update(grasp_pose_methods(gp, t_sw.X_GO))
        r["position_error_mm"] = float(np.linalg.norm(X_GO[:3, 3] - t_sw.X_GO[:3, 3]) * 1e3)
        r["tilt_true_deg"] = tilt_in_jaws_deg(t_sw.X_GO)
        m_true = float(t_sw.phi_S[0])
        r["mass_error_rel"] = float((phi[0] - m_true) / m_true)
        r["com_error_mm"] = float(np.linalg.norm(phi[1:4] / phi[0] - t_sw.phi_S[1:4] / m_true) * 1e3)
        r["grasp_to_switch_s"] = (steps["switch:instant"] - steps["grasp:end"]) * 1e-9
        r["transfer_start_to_switch_s"] = (steps["switch:instant"] - steps["transfer:start"]) * 1e-9
        r["switch_detail"] = attempt.get("switch_detail", "")
        r["hypotheses"] = [(h.label, h.score, h.reject_reason) for h in gp.hypotheses]
    r["estimation_steps"] = attempt["estimation_steps"]
    for what in ("insert", "seat_search"):  # what the place did after the descent, if anything
        if what in attempt:
            r[what] = attempt[what]
    if "jaw_gap_m" in attempt:
        r["jaw_gap_mm"] = attempt["jaw_gap_m"] * 1e3
    if truth["transfer:start"].X_GO is not None:
        r["tilt_at_transfer_start_deg"] = tilt_in_jaws_deg(truth["transfer:start"].X_GO)
    r.update(consistency_counts(inertial))
    if "transfer:end" in steps:
        r["transfer_s"] = (steps["transfer:end"] - steps["transfer:start"]) * 1e-9
        q_a, q_b = commanded["transfer:start"], commanded["transfer:end"]
        limits = JointLimits.of(arm.params, config.limit_scale)
        jm = JointMotion(q_a, limits, config.dt_s)
        r["transfer_plain_s"] = jm.plan_duration_s(q_a, q_b)
        exc = make_excitation(config.excitation_amplitude_rad, config.excitation_base_frequency_hz, config.excitation_ramp_s)
        jm.set_limits(limits.reduced(*exc.peaks()))
        r["transfer_excited_planned_s"] = jm.plan_duration_s(q_a, q_b)
    return r


def run_bin(seed: int, rods: int, config: ControllerConfig, emu_config: EmulatorConfig) -> dict:
    """Pour ``rods`` rods into the bin (seed ``seed``), run the known-part program until it ends, and
    judge every pick and where every rod went."""
    emu = scenarios.build("identical_metal", seed, replace(emu_config, seed=seed), n_parts=rods, depth="off",
                          feeder_dwell_s=FEEDER_DWELL_S)
    return run_known_parts(emu, config, seed)


def run_known_parts(emu: CellEmulator, config: ControllerConfig, seed: int) -> dict:
    """The known-part program on ``emu`` (built with a feeder shuttle) in lockstep until it ends or
    the sim-time limit (``MAX_SIM_S_PER_ROD`` per part); every pick judged from ground truth."""
    cell = load_cell()
    arm = ArmModel(cell)
    log = PickLog(Controller(arm, config, known_parts, lockstep=True))
    engine = VisionEngine(cell, cell.gripper.geometry, n_frames=config.vision_frames, seed=seed)
    # the drain outlasts the shuttle's dwell: the last rod placed is taken (and judged) too
    sim = InProcessCell(emu, log, engine, on_step=log.on_step, drain_s=FEEDER_DWELL_S + 1.0)
    t0 = time.perf_counter()
    run = sim.run(MAX_SIM_S_PER_ROD * len(emu.parts))
    wall = time.perf_counter() - t0
    final = emu.last_output.truth
    X_WF_true = emu.truth_cell.cell.feeder.X_WF
    sim.close()
    picks = [pick_record(a, arm, config, X_WF_true, final.feeder_taken) for a in log.attempts if "transfer:start" in a["steps"]]
    lifted_nothing = [a["end"] or "unfinished" for a in log.attempts if "transfer:start" not in a["steps"]]
    left = [n for n, X in final.X_WO.items() if n not in final.feeder_taken and cell.bin.contains_xy(X[:3, 3])]
    rods = len(emu.parts)
    return {"seed": seed, "rods": rods, "finish": run.finish_reason, "wall_s": wall, "sim_s": run.steps * emu.cycle_s,
            "commands_refused": run.commands_refused, "attempts": len(log.attempts), "picks": picks,
            "attempts_lifting_nothing": dict(Counter(o.split(" (")[0] for o in lifted_nothing)),
            "taken_by_feeder": len(final.feeder_taken), "rods_left_in_bin": len(left),
            "rods_elsewhere": rods - len(left) - len(final.feeder_taken),
            "threshold": load_threshold(PART) or StopRule.threshold_for(config.stop_confidence),
            "controller_counters": dict(log.counters)}


def config_parts(args: argparse.Namespace) -> dict:
    """What the run's figures depend on, as ``freeze`` hashes it (``binpick report`` hashes the same, without a run):
    the settings, the part's reference features, the bins asked for and the first seed."""
    ref = reference_path(PART)
    return dict(controller=ControllerConfig.load(None, args.set), emulator=emulator_config(args).to_dict(),
                reference_sha256=hashlib.sha256(ref.read_bytes()).hexdigest() if ref.exists() else None,
                scene=f"full bins: {args.rods} piston rods poured into the bin, picked until it is empty; the feeder's shuttle "
                      f"takes a rod after {FEEDER_DWELL_S} s at rest", rods=args.rods, picks=args.picks, max_bins=args.max_bins,
                seed=args.seed, **service_models())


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
    from services.estimation.inertial import ReferenceFeatures, StopRule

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
    rule = StopRule(ReferenceFeatures.from_covariance(f_cad, cov), threshold=0.0)  # J_KL as the rule takes it
    J_min = []
    for run in series:
        J = [rule.divergence(f, c) for t, f, c in run if t_min_s <= t <= window_end_s]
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


def plots(picks: list[dict], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    pick = next((r for r in picks if r.get("switched") and r.get("skld")), None)
    if pick is not None:
        t, j = np.array(pick["skld"]).T
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.semilogy(t, np.where(np.isfinite(j), j, np.nan))
        ax.axhline(pick["threshold"], color="r", ls="--", label=f"threshold {pick['threshold']:.1f}")
        ax.set_xlabel("time since the transfer start (s)")
        ax.set_ylabel("SKLD J_KL")
        ax.set_title(f"bin seed {pick['bin_seed']}, {pick['rod']}: switch at {pick['transfer_start_to_switch_s']:.3f} s")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "skld_trial.png", dpi=110)
        plt.close(fig)
        files.append(str(out / "skld_trial.png"))
    errs = {m: [r[k] for r in picks if k in r] for m, k in (("centre of mass + jaw gap", "yaw_error_com_gap_deg"),
                                                           ("principal axes (Eq. 5-6)", "yaw_error_principal_axes_deg"))}
    if any(errs.values()):
        fig, ax = plt.subplots(figsize=(6, 3.5))
        bins = np.linspace(-4, 4, 33)
        for name, e in errs.items():
            if e:
                ax.hist(np.clip(e, -4, 4), bins=bins, alpha=0.6, label=f"{name}: mean |error| {np.mean(np.abs(e)):.2f} deg")
        ax.set_xlabel("angle error about the approach axis (deg, clipped at +-4)")
        ax.set_ylabel("picks")
        ax.set_title(f"{len(picks)} picks from full bins")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "angle_error_hist.png", dpi=110)
        plt.close(fig)
        files.append(str(out / "angle_error_hist.png"))
    return files


def all_picks(bins: list[dict]) -> list[dict]:
    return [dict(p, bin_seed=b["seed"], threshold=b["threshold"]) for b in bins for p in b["picks"]]


def summarise(bins: list[dict]) -> dict:
    picks = all_picks(bins)
    sw = [r for r in picks if r.get("switched")]

    def stat(key, f=lambda x: x):
        v = np.array([f(r[key]) for r in picks if key in r], float)
        return {"mean": float(v.mean()), "median": float(np.median(v)), "max": float(v.max()), "n": int(v.size)} if v.size else None

    def mean_abs(key, scale=1.0):
        v = [abs(r[key]) * scale for r in picks if key in r]
        return float(np.mean(v)) if v else None

    timed = [r for r in picks if "transfer_plain_s" in r]
    plain = np.array([r["transfer_plain_s"] for r in timed])
    actual = np.array([r["transfer_s"] for r in timed])
    timed_sw = [r for r in timed if r.get("switched")]
    plain_sw = np.array([r["transfer_plain_s"] for r in timed_sw])
    excited_sw = np.array([r["transfer_excited_planned_s"] for r in timed_sw])
    outcomes = Counter(r["outcome"] for r in picks)
    nothing = Counter()
    for b in bins:
        nothing.update(b["attempts_lifting_nothing"])
    methods = sorted({r["placement_method"] for r in sw if "placement_method" in r})
    n_rods = sum(b["rods"] for b in bins)
    return {
        "bins": len(bins),
        "rods_in_bins": n_rods,
        "attempts": int(sum(b["attempts"] for b in bins)),
        "picks": len(picks),
        "switched": len(sw),
        "seated": int(sum(r["seated"] for r in picks)),
        "rejected": int(sum(r["outcome"].startswith("rejected") for r in picks)),
        "seat_searches": int(sum("seat_search" in r for r in picks)),
        "seat_searches_seated": int(sum("seat_search" in r and r["seated"] for r in picks)),
        # judged from the truth: rejected rods that hung tilted in the jaws (no hypothesis fits them)
        "rejected_held_tilted_over_10deg": int(sum(r["outcome"].startswith("rejected") and r.get("tilt_at_transfer_start_deg", 0.0) > 10.0
                                                   for r in picks)),
        "re_estimated": int(sum(r["estimation_steps"] > 0 for r in picks)),
        "placement_method": methods[0] if len(methods) == 1 else methods,
        "angle_error_deg_mean": mean_abs("yaw_error_deg"),
        "angle_error_deg_mean_com_gap": mean_abs("yaw_error_com_gap_deg"),
        "angle_error_deg_mean_principal_axes": mean_abs("yaw_error_principal_axes_deg"),
        "angle_error_deg_max_com_gap": max((abs(r["yaw_error_com_gap_deg"]) for r in picks if "yaw_error_com_gap_deg" in r), default=None),
        "angle_error_deg_max_principal_axes": max((abs(r["yaw_error_principal_axes_deg"]) for r in picks if "yaw_error_principal_axes_deg" in r), default=None),
        "mass_error_pct_mean": mean_abs("mass_error_rel", 100.0),
        "com_error_mm_mean": mean_abs("com_error_mm"),
        # every pick's transfer against the time-optimal one between the same joint positions
        "transfer_increase_pct_all": float(100 * (actual.mean() / plain.mean() - 1)) if plain.size else None,
        "transfer_s_actual_mean": float(actual.mean()) if actual.size else None,
        "transfer_s_time_optimal_mean": float(plain.mean()) if plain.size else None,
        "transfer_increase_pct_without_switch": float(100 * (excited_sw.mean() / plain_sw.mean() - 1)) if plain_sw.size else None,
        "estimates_published": int(sum(r["estimates_published"] for r in picks)),
        "estimates_projected": int(sum(r["estimates_projected"] for r in picks)),
        "raw_estimates_inconsistent": int(sum(r["raw_estimates_inconsistent"] for r in picks)),
        "physically_inconsistent_used": int(sum(r["physically_inconsistent_used"] for r in picks)),
        "switch_estimates_projected": int(sum(bool(r.get("switch_estimate_projected")) for r in sw)),
        "abs_angle_error_deg": stat("yaw_error_deg", abs),
        "abs_mass_error_rel": stat("mass_error_rel", abs),
        "com_error_mm": stat("com_error_mm"),
        "grasp_position_error_mm": stat("position_error_mm"),
        "grasp_to_switch_s": stat("grasp_to_switch_s"),
        "transfer_start_to_switch_s": stat("transfer_start_to_switch_s"),
        "pick_outcomes": dict(outcomes),
        "attempts_lifting_nothing": dict(nothing),
        "rods_taken_by_feeder": int(sum(b["taken_by_feeder"] for b in bins)),
        "rods_left_in_bins": int(sum(b["rods_left_in_bin"] for b in bins)),
        "rods_elsewhere": int(sum(b["rods_elsewhere"] for b in bins)),
        "bins_emptied": int(sum(b["rods_left_in_bin"] == 0 for b in bins)),
        "finish_reasons": dict(Counter(b["finish"].split(" (")[0] for b in bins)),
        "commands_refused": int(sum(b["commands_refused"] for b in bins)),
    }


def write_report(out: Path, digest: str, argv: list[str], frozen: dict, bins: list[dict], files: list[str],
                 complete: bool, emulator_perturbed: bool) -> None:
    report = {"config_hash": digest, "command": "binpick experiment piston-rods " + " ".join(argv), "complete": complete,
              "emulator_perturbed": emulator_perturbed, "bins_done": len(bins), "summary": summarise(bins),
              "frozen_config": frozen, "bins": bins, "plots": files}
    with open(out / "piston_rods.json", "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1, default=float)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick experiment piston-rods", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--picks", type=int, default=100, help="run bins until this many rods were lifted out (default: %(default)s)")
    parser.add_argument("--rods", type=int, default=12, help="rods poured into each bin (default: %(default)s)")
    parser.add_argument("--max-bins", type=int, default=40, help="stop after this many bins even if --picks is not reached (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first bin (bin k uses seed + k; default: %(default)s)")
    parser.add_argument("--jobs", type=int, default=1, help="bins run at once in worker processes (default: %(default)s; results do not depend on it)")
    parser.add_argument("--out", default="out/piston_rods", help="folder for the JSON and PNG files")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="controller setting override")
    parser.add_argument("--make-reference", type=int, metavar="RUNS", default=0,
                        help="instead: RUNS dedicated estimation runs (one rod alone each) -> config/parts/piston_rod_reference.json")
    parser.add_argument("--ideal-cell", action="store_true", help="the emulator without its calibration-sized errors (truth = the cell file)")
    return parser


def emulator_config(args: argparse.Namespace) -> EmulatorConfig:
    """No depth rendered by the emulator itself (the in-process cell renders vision's frames);
    --ideal-cell: no perturbation."""
    return replace(EMULATOR_CONFIG, perfect_calibration=bool(getattr(args, "ideal_cell", False)))


def _run_bin_job(job: tuple) -> dict:
    return run_bin(*job)


def bin_line(b: dict, picks_so_far: int) -> str:
    seated_n = sum(p["seated"] for p in b["picks"])
    errs = [abs(p["yaw_error_deg"]) for p in b["picks"] if "yaw_error_deg" in p]
    return (f"bin seed {b['seed']}: {len(b['picks'])} picks of {b['attempts']} attempts, {seated_n} seated, "
            f"{b['rods_left_in_bin']} of {b['rods']} rods left; mean |angle error| {np.mean(errs) if errs else float('nan'):.2f} deg; "
            f"{b['finish']}; sim {b['sim_s']:.0f} s, wall {b['wall_s']:.0f} s  [{picks_so_far} picks]")


def print_summary(s: dict, digest: str, perturbed: bool, out: Path, files: list[str]) -> None:
    n = s["picks"]
    print(f"\npiston rods from full bins: {s['bins']} bins of rods, {s['attempts']} attempts, {n} picks, "
          f"configuration hash {digest}{'' if perturbed else ', ideal cell'}")
    print(f"  seated {s['seated']}/{n}, switched {s['switched']}, rejected {s['rejected']} ({s['rejected_held_tilted_over_10deg']} "
          f"held over 10 deg tilted), re-estimated {s['re_estimated']}; pick outcomes {s['pick_outcomes']}; "
          f"seat searches {s['seat_searches']} ({s['seat_searches_seated']} seated)")
    print(f"  attempts that lifted nothing {s['attempts_lifting_nothing']}; rods left in the bins {s['rods_left_in_bins']}, "
          f"elsewhere {s['rods_elsewhere']}, bins emptied {s['bins_emptied']}/{s['bins']}; bins ended {s['finish_reasons']}")
    if s["angle_error_deg_mean"] is not None:
        print(f"  angle_error_deg_mean {s['angle_error_deg_mean']:.2f} deg (the placement's method: {s['placement_method']}; paper 2.7 deg)")
        for name, key in (("centre of mass + jaw gap", "com_gap"), ("principal axes (Eq. 5-6)", "principal_axes")):
            if s[f"angle_error_deg_mean_{key}"] is not None:
                print(f"    {name}: angle_error_deg_mean_{key} {s[f'angle_error_deg_mean_{key}']:.2f} deg (max {s[f'angle_error_deg_max_{key}']:.2f})")
        print(f"  mass_error_pct_mean {s['mass_error_pct_mean']:.2f} %, com_error_mm_mean {s['com_error_mm_mean']:.2f} mm; "
              f"transfer start to switch {s['transfer_start_to_switch_s']['mean']:.3f} s")
    if s["transfer_increase_pct_all"] is not None:
        print(f"  transfer_increase_pct_all {s['transfer_increase_pct_all']:+.1f} % ({s['transfer_s_actual_mean']:.3f} s against the "
              f"time-optimal {s['transfer_s_time_optimal_mean']:.3f} s, every pick); with the excitation and no switch "
              f"{s['transfer_increase_pct_without_switch']:+.1f} % (paper about +20 %)")
    print(f"  inertial estimates published {s['estimates_published']}, raw ones physically inconsistent {s['raw_estimates_inconsistent']}, "
          f"projected {s['estimates_projected']} (at the switch {s['switch_estimates_projected']}); "
          f"physically_inconsistent_used {s['physically_inconsistent_used']}")
    print(f"  wrote {out / 'piston_rods.json'}" + (f" and {', '.join(files)}" if files else ""))


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    config = ControllerConfig.load(None, args.set)
    emu_config = emulator_config(args)
    if args.make_reference:
        return make_reference(args.make_reference, args.seed, config, emu_config, argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    frozen, digest = freeze(**config_parts(args))
    bins: list[dict] = []
    picks = 0
    jobs = [(args.seed + k, args.rods, config, emu_config) for k in range(args.max_bins)]
    pool = None
    if args.jobs > 1:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(args.jobs)
    try:
        # bins in seed order, taken until the picks are in: which bins count depends on the picks
        # alone (a worker's bin beyond them is dropped), not on --jobs or on which finished first
        results = pool.imap(_run_bin_job, jobs) if pool is not None else map(_run_bin_job, jobs)
        for b in results:
            bins.append(b)
            picks += len(b["picks"])
            print(bin_line(b, picks), flush=True)
            # after every bin, so a run stopped early leaves the bins it finished, marked partial
            write_report(out, digest, argv, frozen, bins, [], complete=False, emulator_perturbed=emu_config.perturbed)
            if picks >= args.picks:
                break
    finally:
        if pool is not None:
            pool.terminate()
    files = plots(all_picks(bins), out)
    write_report(out, digest, argv, frozen, bins, files, complete=True, emulator_perturbed=emu_config.perturbed)
    print_summary(summarise(bins), digest, emu_config.perturbed, out, files)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
