"""The MCAP fixture of one transfer motion: its sensor traffic and the estimation's outputs.

Regenerate (after a change that is meant to change the estimates) with

    .venv/bin/python -m tests.known_part.fixture

It runs one piston-rod trial in the in-process cell (seed SEED, the known-part program with the
frozen controller settings, reference and stop threshold written into the file), and keeps the gripper alone
from the approach's start to the rest's end (the online gripper calibration and the rest samples) and the transfer from its start to two cycles after the switch: the four sensor streams
(JR3, ADIS, joint state, gripper state) as the emulator service publishes them, the cycle events
that mark the phases (rest start, transfer start, switch), every estimation/inertial message the
controller published in those cycles (covariances in every COV_EVERY-th one only, to keep the file
small) and the estimation/grasp_pose of the switch.

:func:`replay` feeds the recorded sensor messages through the controller's FrameAssembler into the
program's per-cycle code (:class:`TransferEstimation`), as the service would.
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from binpick import codec, keys
from binpick.cell.cell import load_cell
from binpick.msgs.convert import pose_X, set_pose
from binpick.msgs.v1 import cycle_pb2, estimation_pb2
from services.estimation.config import ControllerConfig
from services.estimation.frame_assembler import FrameAssembler
from services.estimation.inertial import ReferenceFeatures, StopRule
from services.estimation.known_part.grasp_pose import known_part_description
from services.estimation.known_part.transfer_estimation import TransferEstimation
from services.recorder.mcap_reader import McapReader
from services.recorder.mcap_writer import McapWriter
from services.recorder.samples import iter_samples_by_stamp
from services.recorder.sink import SampleSink

PATH = Path(__file__).resolve().parents[1] / "fixtures" / "known_part_transfer.mcap"
SEED = 1001
COV_EVERY = 25
META = "known_part_fixture"
SENSOR_TOPICS = (keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE, keys.GRIPPER_STATE)


def inertial_msg(e, stamp_ns: int, step: int, with_cov: bool) -> estimation_pb2.InertialEstimate:
    msg = estimation_pb2.InertialEstimate(skld=e.skld, samples=e.samples, estimation_step=e.estimation_step,
                                          projected=e.projected)
    msg.phi.extend(e.phi.tolist())
    msg.phi_raw.extend(e.phi_raw.tolist())
    msg.features.extend(e.features.tolist())
    if with_cov:
        msg.covariance.extend(e.covariance.ravel().tolist())
        msg.feature_covariance.extend(e.feature_covariance.ravel().tolist())
    msg.header.stamp_ns, msg.header.step, msg.header.frame_id = stamp_ns, step, "jr3_S"
    return msg


def grasp_pose_msg(g, stamp_ns: int, step: int) -> estimation_pb2.GraspPoseEstimate:
    msg = estimation_pb2.GraspPoseEstimate(chosen=g.chosen, skld=g.skld, converged=g.converged)
    for h in g.hypotheses:
        set_pose(msg.hypotheses.add(score=h.score, label=h.label, reject_reason=h.reject_reason).X_GO, h.X_GO)
    set_pose(msg.X_GO, g.hypotheses[g.chosen].X_GO)
    msg.header.stamp_ns, msg.header.step, msg.header.frame_id = stamp_ns, step, "gripper_G"
    return msg


def event_msg(phase: str, edge: str, stamp_ns: int, step: int, detail: str = "") -> cycle_pb2.CycleEvent:
    edges = {"start": cycle_pb2.CycleEvent.START, "end": cycle_pb2.CycleEvent.END, "instant": cycle_pb2.CycleEvent.INSTANT}
    msg = cycle_pb2.CycleEvent(phase=phase, edge=edges[edge], detail=detail)
    msg.header.stamp_ns, msg.header.step = stamp_ns, step
    return msg


def build(path: Path = PATH, seed: int = SEED) -> dict:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from experiments.inproc_cell import InProcessCell
    from experiments.piston_rods import RecordingController, rod_in_bin
    from services.estimation.arm import ArmModel
    from services.estimation.controller import Controller
    from services.estimation.known_part.reference import reference_path
    from services.estimation.programs.known_parts import known_parts
    from services.vision.engine import VisionEngine
    from sim.config import EmulatorConfig
    from sim.emulator import CellEmulator
    from sim.messages import gripper_state_msg, imu_msg, joint_state_msg, wrench_msg
    from sim.scenes import Q_PARK_RAD

    cell = load_cell()
    config = replace(ControllerConfig(), max_attempts=1)
    emu = CellEmulator(replace(EmulatorConfig(depth=False), seed=seed), parts=(rod_in_bin(seed, cell),),
                       q_init_rad=np.array(Q_PARK_RAD), depth="off")
    rec = RecordingController(Controller(ArmModel(cell), config, known_parts, lockstep=True))
    outputs, marks = {}, {}

    def on_step(out, events):
        outputs[out.step] = out
        for e in events:
            marks.setdefault(f"{e.phase}:{e.edge}", (out.step, out.stamp_ns, e.detail))

    sim = InProcessCell(emu, rec, VisionEngine(cell, cell.gripper.geometry, seed=seed), on_step=on_step, drain_s=0.0)
    sim.run(30.0)
    sim.close()
    if "switch:instant" not in marks:
        raise RuntimeError(f"seed {seed}: the stop rule did not fire during the transfer; choose another seed")
    approach, rest = marks["approach:start"][0], marks["rest:start"][0]
    start, switch = marks["transfer:start"][0], marks["switch:instant"][0]
    steps = list(range(approach, rest + config.rest_cycles + 1)) + list(range(start, switch + 3))
    path.parent.mkdir(parents=True, exist_ok=True)
    sink = SampleSink(McapWriter(path, compression="zstd", overwrite=True))

    def put(topic, msg):
        sink.add(topic.key(), codec.encode(msg), None, msg.header.stamp_ns)

    for k in steps:
        o = outputs[k]
        for topic, conv in zip(SENSOR_TOPICS, (wrench_msg, imu_msg, joint_state_msg, gripper_state_msg)):
            put(topic, conv(o))
        for name, (step, stamp, detail) in marks.items():
            if step == k and name in ("approach:start", "rest:start", "transfer:start", "switch:instant"):
                put(keys.CYCLE_EVENTS, event_msg(*name.split(":"), stamp, step, detail))
    n = 0
    for stamp, step, e in rec.inertial:
        if start <= step <= switch:
            put(keys.INERTIAL_ESTIMATE, inertial_msg(e, stamp, step, n % COV_EVERY == 0 or step == switch))
            n += 1
    stamp, g = rec.grasp_pose
    put(keys.GRASP_POSE, grasp_pose_msg(g, stamp, switch))
    ref = json.loads(reference_path(config.known_part).read_text())
    meta = {"seed": str(seed), "controller_config": json.dumps(asdict(config), sort_keys=True),
            "reference": json.dumps({"f": ref["f"], "cov": ref["cov"], "threshold": ref.get("threshold")}),
            "command": ".venv/bin/python -m tests.known_part.fixture"}
    sink.writer.finish({META: meta})
    return {"path": str(path), "bytes": path.stat().st_size, "steps": len(steps), "estimates": n, "switch_step": switch}


@dataclass
class Recorded:
    estimates: dict          # step -> InertialEstimate
    grasp_pose: estimation_pb2.GraspPoseEstimate
    marks: dict              # "phase:edge" -> step
    frames: dict             # step -> SensorFrame
    config: ControllerConfig
    reference: ReferenceFeatures
    threshold: float


def load(path: Path = PATH) -> Recorded:
    reader = McapReader(path)
    assembler = FrameAssembler()
    frames, estimates, marks, grasp = {}, {}, {}, None
    for s in iter_samples_by_stamp(reader):
        msg = codec.decode(s.msg_type, s.payload)
        if s.key == keys.INERTIAL_ESTIMATE.key():
            estimates[int(msg.header.step)] = msg
        elif s.key == keys.GRASP_POSE.key():
            grasp = msg
        elif s.key == keys.CYCLE_EVENTS.key():
            edge = {cycle_pb2.CycleEvent.START: "start", cycle_pb2.CycleEvent.END: "end", cycle_pb2.CycleEvent.INSTANT: "instant"}[msg.edge]
            marks[f"{msg.phase}:{edge}"] = int(msg.header.step)
        else:
            frame = assembler.add(msg)
            if frame is not None:
                frames[frame.step] = frame
    meta = reader.state.metadata[META]
    cfg = ControllerConfig(**json.loads(meta["controller_config"]))
    ref = json.loads(meta["reference"])
    threshold = ref["threshold"] if ref.get("threshold") is not None else StopRule.threshold_for(cfg.stop_confidence)
    return Recorded(estimates, grasp, marks, frames, cfg, ReferenceFeatures.from_covariance(np.array(ref["f"]), np.array(ref["cov"])),
                    float(threshold))


def replay(rec: Recorded):
    """The recorded frames through the program's per-cycle code; returns (results by step, switch step)."""
    cfg = rec.config
    part = known_part_description(cfg.known_part)
    est = TransferEstimation(load_cell(), part, rec.reference, rec.threshold,
                             cfg.inner_grasp_depth_m, cfg.stop_min_cycles, switch=cfg.stop_rule, dt_s=cfg.dt_s,
                             refine=cfg.refine_inner_grasp)
    est.reset()
    a, r = rec.marks["approach:start"], rec.marks["rest:start"]
    est.begin_approach(rec.frames[a])
    for k in range(a + 1, r + 1):
        est.approach_cycle(rec.frames[k])
    for k in range(r + 1, r + cfg.rest_cycles + 1):
        est.add_rest(rec.frames[k])
    t = rec.marks["transfer:start"]
    est.start(rec.frames[t])
    results, switch = {}, None
    k = t + 1
    while k in rec.frames:
        res = est.cycle(rec.frames[k])
        results[k] = res
        if res.fired_now:
            switch = k
            break
        k += 1
    return results, switch


def X_GO_of(msg) -> np.ndarray:
    return pose_X(msg.X_GO)


if __name__ == "__main__":
    print(json.dumps(build(), indent=1))
    sys.exit(0)
