"""``binpick controller``: the real-time service (the paper's QNX PC).

One loop thread answers every step's sensor frame with the next joint setpoints (in lockstep the
emulator waits for them; in real time they must arrive within the 2 ms cycle), runs the cycle of
Fig. 6 through :class:`Controller`, asks the vision service for gripper poses, and publishes cycle
events. A reader thread pulls the step's sensor samples and hands over complete frames; the one
Zenoh callback (vision replies) only decodes and enqueues.
"""
from __future__ import annotations

import argparse
import gc
import importlib
import logging
import queue
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.msgs.convert import pose_in_frame, pose_X, set_pose, set_vec3, vec3
from binpick.msgs.v1 import cycle_pb2, estimation_pb2, robot_pb2, sensors_pb2, vision_pb2
from binpick.service import ServiceFrame, add_common_args
from binpick.service.frame import tune_for_realtime
from binpick.service.stats import DurationLog
from services.estimation.arm import ArmModel
from services.estimation.cell_view import CellViewPublisher
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.drive_hold import DriveHoldReports
from services.estimation.frame_assembler import FrameAssembler
from services.estimation.sensor_frame import SensorFrame
from services.estimation.setpoint import ControlOutput
from services.estimation.vision_link import VisionHypothesis, VisionPose

log = logging.getLogger("binpick.controller")

# program name -> (module, function), imported when chosen: the known-part program's estimators pull
# in filterpy and with it scipy.stats, a second of start-up the unknown-objects program does not need
PROGRAMS = {"unknown-objects": ("services.estimation.programs.unknown_objects", "unknown_objects"),
            "known-parts": ("services.estimation.programs.known_parts", "known_parts")}


def program(name: str):
    module, function = PROGRAMS[name]
    return getattr(importlib.import_module(module), function)


_STATUS = {
    vision_pb2.GripperPoseResult.POSE: "pose",
    vision_pb2.GripperPoseResult.NO_VALID_POSE: "no valid pose",
    vision_pb2.GripperPoseResult.BIN_EMPTY: "bin empty",
    vision_pb2.GripperPoseResult.INVALID_FRAME: "invalid frame",
}
_SENSOR_RESTART = object()  # the reader's word to the loop: the sensor streams started over
_EDGE = {"start": cycle_pb2.CycleEvent.START, "end": cycle_pb2.CycleEvent.END, "instant": cycle_pb2.CycleEvent.INSTANT}


def vision_pose_from_msg(msg: vision_pb2.GripperPoseResult) -> VisionPose:
    return VisionPose(
        status=_STATUS.get(msg.status, "invalid frame"),
        request_stamp_ns=int(msg.request_stamp_ns),
        newest_frame_stamp_ns=int(msg.header.stamp_ns),
        X_WG=pose_X(msg.X_WG) if msg.status == vision_pb2.GripperPoseResult.POSE else None,
        approach_depth_m=msg.approach_depth_m,
        hypotheses=[VisionHypothesis(pose_X(h.X_WG) if h.HasField("X_WG") else None, h.approach_depth_m, h.score,
                                     not h.reject_reason and h.HasField("X_WG"),
                                     vec3(h.p_w) if h.HasField("p_w") else None, h.reject_reason, h.to_support)
                    for h in msg.hypotheses if h.HasField("X_WG") or h.HasField("p_w")],
        to_support=msg.to_support,
        reason=msg.reason,
        compute_ms=msg.timings.total_ms,
    )


# encoders of an arm held at a joint limit read past it by its sag and servo lag, never by this much
_REACH_MARGIN_RAD = 0.05


def out_of_reach(msg, lower_rad: np.ndarray, upper_rad: np.ndarray) -> str | None:
    """Why a joint state or robot state names joint angles the arm cannot have (past its limits by
    more than the margin), or None: the controller's check at its edge, beyond the codec's contract
    (plans start from these angles, and no trajectory starts outside the limits)."""
    if isinstance(msg, robot_pb2.RobotState):
        q = msg.commanded_position_rad
    elif isinstance(msg, sensors_pb2.JointState):
        q = msg.position_rad
    else:
        return None
    if not len(q):
        return None
    q = np.asarray(q)
    if np.all(q >= lower_rad - _REACH_MARGIN_RAD) and np.all(q <= upper_rad + _REACH_MARGIN_RAD):
        return None
    return f"joint angles {np.round(q, 3).tolist()} rad are outside the arm's limits"


class ControllerService:
    def __init__(self, frame: ServiceFrame, controller: Controller, lockstep: bool, exit_when_done: bool = False,
                 cycle_log: DurationLog | None = None):
        self.frame = frame
        self.ctl = controller
        self.lockstep = lockstep
        # The step's samples are pulled from Zenoh's channels by one reader thread, which assembles
        # the frame and hands it to the loop: no Python on Zenoh's threads. A callback per sample
        # cost a GIL hand-over and a thread wake-up each; under SCHED_FIFO `perf` put a quarter of
        # the controller's CPU in the scheduler's context switches.
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.assembler = FrameAssembler()
        self._samples = [frame.pull_subscriber(t) for t in (keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE)]
        if not lockstep:  # drive faults (a lockstep cell never stalls, so never refuses for it)
            self._samples.append(frame.pull_subscriber(keys.ROBOT_STATE))
        self._last_sample = frame.pull_subscriber(keys.GRIPPER_STATE)  # the emulator publishes it last in a step
        self._reader_error: BaseException | None = None
        self._held_rad: tuple[int, list[float]] | None = None  # (step, setpoint) of the newest robot/state
        self.holds = DriveHoldReports()
        # the arm's range, not the controller's soft limits: encoders read an arm at its limit
        self._range_rad = (controller.arm.params.lower, controller.arm.params.upper)
        self._reader = threading.Thread(target=self._read_sensors, name="sensor-reader", daemon=True)
        frame.subscriber(keys.VISION_RESULT, on_message=self.inbox.put)
        self.pub_command = frame.publisher(keys.ROBOT_COMMAND)
        self.pub_request = frame.publisher(keys.VISION_REQUEST)
        self.pub_events = frame.publisher(keys.CYCLE_EVENTS)
        self.pub_inertial = frame.publisher(keys.INERTIAL_ESTIMATE)
        self.pub_grasp_pose = frame.publisher(keys.GRASP_POSE)
        self.pub_place_pose = frame.publisher(keys.PLACE_POSE)
        self._restart_pending = False
        self.cycle_index = 0
        self.attempt = 0
        self.compute = frame.stats.latency("cycle_compute")
        self.overruns = 0
        self.command = robot_pb2.RobotCommand()
        self.exit_when_done = exit_when_done
        self.finish_logged = False
        self.cycle_log = cycle_log  # every cycle's compute while the program runs (for benchmarks)
        self.view = CellViewPublisher(frame, controller.arm)

    def _read_sensors(self) -> None:
        """Reader thread: wakes for the step's last sample, takes the step's others from their
        channels, and puts each complete frame (and each drive fault) in the loop's inbox."""
        try:
            while not self.frame.stop.is_set():
                last = self._last_sample.recv()
                for sub in self._samples:
                    while (received := sub.try_recv()) is not False:
                        if received is not None:
                            self._sample(received)
                if last is not None:
                    self._sample(last)
        except zenoh.ZError:
            pass  # the session closed: the service is stopping
        except BaseException as exc:  # the loop raises it: a controller without sensors must not run on
            self._reader_error = exc
            self.inbox.put(None)

    def _sample(self, received) -> None:
        why = out_of_reach(received.msg, *self._range_rad)
        if why is not None:
            self.frame.drops.add(received.key, why, "range")
            return
        if received.key.endswith(keys.ROBOT_STATE.suffix):
            self._held_rad = (int(received.msg.header.step), list(received.msg.commanded_position_rad))
            self.holds.on_state(self._held_rad[0], received.msg.holding, self._held_rad[1],
                               received.msg.last_command_age_steps)
            if received.msg.fault.code:  # only faults matter here: the rest of the state comes with the frames
                self.inbox.put(received)
            return
        restarts = self.assembler.restarts
        sensor_frame = self.assembler.add(received.msg, received.new_stream)
        if self.assembler.restarts != restarts:
            log.warning("the sensor streams started over (%s at step %d): the emulator restarted", received.key,
                        received.msg.header.step)
            self.frame.stats.count("sensor_restarts")
            self.inbox.put(_SENSOR_RESTART)
        if sensor_frame is not None:
            self.inbox.put(sensor_frame)

    def _take(self, item) -> SensorFrame | None:
        """A sensor frame is returned; a vision reply or a drive fault goes to the controller."""
        if isinstance(item, SensorFrame):
            return item
        if item is None:
            raise RuntimeError("the sensor reader failed") from self._reader_error
        if item is _SENSOR_RESTART:
            self._restart_pending = True
            return None
        if item.key.endswith(keys.VISION_RESULT.suffix):
            self._take_vision(item)
            return None
        state = item.msg  # robot/state with a fault
        held = np.array(state.commanded_position_rad) if state.commanded_position_rad else None
        self.ctl.on_drive_fault(int(state.fault.step), state.fault.message, held)
        return None

    def _take_vision(self, received) -> None:
        self.ctl.deliver_vision(vision_pose_from_msg(received.msg))

    def run(self) -> str:
        stats = self.frame.stats
        if not self.lockstep:
            tune_for_realtime()
        gc.collect()
        gc.freeze()
        gc.disable()  # no collector pauses in the loop; collected when the loop is idle
        self._reader.start()
        idle_cycles = 0
        try:
            while not self.frame.stop.is_set():
                try:
                    received = self.inbox.get(timeout=0.2)
                except queue.Empty:
                    gc.collect(0)
                    continue
                sensor_frame = self._take(received)
                if not self.lockstep:
                    # answer the newest step only: a command for a step the emulator has passed is held anyway
                    while True:
                        try:
                            newer = self._take(self.inbox.get_nowait())
                        except queue.Empty:
                            break
                        if newer is not None:
                            if sensor_frame is not None:
                                stats.count("stale_frames_skipped")
                            sensor_frame = newer
                if sensor_frame is None:
                    continue
                if self._restart_pending:
                    self._restart_pending = False
                    held = self._held_rad  # the new drives' setpoint, read before this step's last sample
                    self.ctl.on_sensor_restart(held[1] if held is not None and held[0] == sensor_frame.step else None)
                hold = self.holds.for_frame(sensor_frame.step)  # robot/state comes before a step's last sample
                if hold is not None:
                    self.ctl.on_drives_holding(*hold)
                deadline = self.ctl.vision_deadline_ns()
                if self.lockstep and deadline is not None and sensor_frame.stamp_ns >= deadline:
                    if not self._block_for_vision():
                        break
                t0 = time.perf_counter()  # the cycle's own compute: controller + encoding + publishing
                out = self.ctl.on_frame(sensor_frame)
                self._publish(out, sensor_frame.stamp_ns)
                dt_ms = (time.perf_counter() - t0) * 1e3
                self.compute.add(dt_ms)
                if self.cycle_log is not None and not self.finish_logged:
                    self.cycle_log.add(dt_ms)
                t1 = time.perf_counter()  # the view after the command: it never delays the drives
                if self.view.on_cycle(sensor_frame, self.ctl.held_X_GO):
                    self.view.cost.add((time.perf_counter() - t1) * 1e3)
                if dt_ms > 2.0:
                    self.overruns += 1
                    stats.count("deadline_overruns")
                self.frame.last_stamp_ns = sensor_frame.stamp_ns
                stats.set_value("late_or_incomplete_samples", self.assembler.dropped_incomplete)
                idle_cycles += 1
                if idle_cycles % 250 == 0:  # the program's own counters (catch-up cycles, recoveries, ...), twice a second
                    for name, value in self.ctl.counters.items():
                        stats.set_value(name, value)
                if idle_cycles >= 250 and dt_ms < 1.0:
                    gc.collect(0)
                    idle_cycles = 0
                if out.finished and not self.finish_logged:
                    # the servo loop keeps answering (holding the arm) like a real controller, unless asked to exit
                    self.finish_logged = True
                    log.info("program finished at %.3f s sim time: %s", sensor_frame.t_s, self.ctl.finish_reason)
                    stats.set_value("finished", 1.0)
                    if self.exit_when_done:
                        return self.ctl.finish_reason
        finally:
            # frozen objects are never collected: Ruckig's (nanobind) would be reported as leaked at exit
            gc.unfreeze()
            gc.enable()
        return self.ctl.finish_reason if self.ctl.finished else "stopped"

    def _block_for_vision(self) -> bool:
        """Lockstep: hold the cell (send nothing) until the vision reply is in."""
        waited = 0.0
        while not self.frame.stop.is_set():
            try:
                received = self.inbox.get(timeout=0.5)
            except queue.Empty:
                waited += 0.5
                if waited >= 5.0 and waited % 5.0 < 0.5:
                    log.warning("lockstep: still waiting for the vision service's reply (%.0f s)", waited)
                continue
            if isinstance(received, SensorFrame):
                # a frame of a later step cannot exist in lockstep (the emulator waits for this step's command)
                log.warning("lockstep: sensor frame of step %d while waiting for vision; dropped", received.step)
                continue
            if self._take(received) is None and self.ctl.vision_deadline_ns() is None:
                return True
        return False

    def _publish(self, out: ControlOutput, stamp_ns: int) -> None:
        if out.vision_request is not None:
            req = out.vision_request
            msg = vision_pb2.GripperPoseRequest(
                grasp_type=vision_pb2.INNER if req.grasp_type == "inner" else vision_pb2.OUTER,
                n_frames=self.ctl.config.vision_frames, exclude_radius_m=req.exclude_radius_m,
                min_frame_stamp_ns=req.frames_from_ns)
            msg.header.stamp_ns, msg.header.step, msg.header.frame_id = stamp_ns, out.step, "world"
            for p in req.exclude_p_W:
                set_vec3(msg.exclude_p_w.add(), p)
            self.pub_request.put(msg)
        for event in out.events:
            if event.phase == "run" and event.edge == "instant":  # a drive fault and its recovery: kept in the log too
                log.warning("%s", event.detail)
            if event.phase == "attempt" and event.edge == "start":
                self.attempt += 1
            if event.phase == "attempt" and event.edge == "end":
                self.cycle_index += 1
            msg = cycle_pb2.CycleEvent(cycle=self.cycle_index, attempt=self.attempt, phase=event.phase,
                                       edge=_EDGE[event.edge], dead_time_s=event.dead_time_s, detail=event.detail)
            msg.header.stamp_ns, msg.header.step = stamp_ns, out.step
            self.pub_events.put(msg)
        self._publish_estimates(out, stamp_ns)
        cmd = self.command
        cmd.header.stamp_ns, cmd.header.step, cmd.header.frame_id = stamp_ns, out.step, "joints"
        cmd.position_rad[:] = out.position_rad.tolist()
        cmd.velocity_radps[:] = out.velocity_rad_s.tolist()
        cmd.acceleration_radps2[:] = out.acceleration_rad_s2.tolist()
        cmd.reset_fault = out.reset_fault
        if out.gripper is not None:
            cmd.gripper_action = robot_pb2.GripperCommand.CLOSE if out.gripper == "close" else robot_pb2.GripperCommand.OPEN
        else:
            cmd.ClearField("gripper_action")
        self.pub_command.put(cmd)


    def _publish_estimates(self, out: ControlOutput, stamp_ns: int) -> None:
        if out.inertial is not None:
            e = out.inertial
            msg = estimation_pb2.InertialEstimate(skld=e.skld, samples=e.samples, estimation_step=e.estimation_step,
                                                  projected=e.projected)
            msg.phi.extend(e.phi.tolist())
            if e.phi_raw is not None:
                msg.phi_raw.extend(e.phi_raw.tolist())
            msg.covariance.extend(e.covariance.ravel().tolist())
            msg.features.extend(e.features.tolist())
            msg.feature_covariance.extend(e.feature_covariance.ravel().tolist())
            msg.header.stamp_ns, msg.header.step, msg.header.frame_id = stamp_ns, out.step, "jr3_S"
            self.pub_inertial.put(msg)
        if out.grasp_pose is not None:
            g = out.grasp_pose
            msg = estimation_pb2.GraspPoseEstimate(chosen=g.chosen, skld=g.skld, converged=g.converged)
            for h in g.hypotheses:
                hyp = msg.hypotheses.add(score=h.score, label=h.label, reject_reason=h.reject_reason)
                set_pose(hyp.X_GO, h.X_GO)
            if g.chosen >= 0:
                set_pose(msg.X_GO, g.hypotheses[g.chosen].X_GO)
            msg.header.stamp_ns, msg.header.step, msg.header.frame_id = stamp_ns, out.step, "gripper_G"
            self.pub_grasp_pose.put(msg)
        if out.place_pose_W is not None:
            self.pub_place_pose.put(pose_in_frame(out.place_pose_W, "world", stamp_ns))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick controller", description=__doc__)
    add_common_args(parser)
    parser.add_argument("--program", choices=sorted(PROGRAMS), default="unknown-objects", help="robot program (default: %(default)s)")
    parser.add_argument("--mode", dest="run_mode", choices=("lockstep", "realtime"), default="realtime",
                        help="lockstep: answer every step, block for vision at its modelled deadline; realtime: keep pace (default: %(default)s)")
    parser.add_argument("--sequential", action="store_true", help="baseline: ask for vision only after each place motion")
    parser.add_argument("--config", help="controller settings JSON (keys of ControllerConfig)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one setting, repeatable")
    parser.add_argument("--exit-when-done", action="store_true", help="exit when the program ends (default: keep serving)")
    parser.add_argument("--cycle-log", type=Path, metavar="PATH.npy",
                        help="at exit, write the compute time (ms, float32) of every cycle the program ran (binpick bench control)")
    args = parser.parse_args(argv)
    overrides = list(args.set) + (["sequential=true"] if args.sequential else [])
    config = ControllerConfig.load(args.config, overrides)
    lockstep = args.run_mode == "lockstep"
    arm = ArmModel(load_cell())
    with ServiceFrame.from_args("controller", args, ready_on_enter=False) as frame:
        controller = Controller(arm, config, program(args.program), lockstep=lockstep)
        cycle_log = DurationLog() if args.cycle_log else None
        service = ControllerService(frame, controller, lockstep, exit_when_done=args.exit_when_done, cycle_log=cycle_log)
        frame.ready()
        try:
            reason = service.run()
        finally:
            if cycle_log is not None:
                np.save(args.cycle_log, cycle_log.values())
        log.info("controller: %s; cycle compute p50 %.3f ms p99 %.3f ms max %.3f ms, %d overruns",
                 reason, service.compute.percentile(50), service.compute.percentile(99), service.compute.max_ms, service.overruns)
    return 0
