"""``binpick sim``: the MuJoCo hardware emulator as a Zenoh service.

Publishes every 2 ms step's JR3 wrench, ADIS IMU, joint state, robot state and gripper state (same
stamp and step index), Kinect depth at 30 Hz (16UC1 mm) with its camera info, and ground truth on
``sim/truth/*`` (grasp every step, part poses with every depth frame). Takes joint setpoints on
``robot/command`` (header.step = the step the command answers) and open/close on ``gripper/command``.

Modes:
  lockstep  publish step n, wait for the command that answers n, step; gripper commands that
            name a step <= n are applied with it. Same seed and commands give the same streams.
  realtime  step on the wall clock; each tick takes the newest setpoint (held and counted if it
            does not answer the current step); reports the real-time factor and late ticks.

A refused setpoint (joint limit, jump) sets a fault on ``robot/state`` and the arm holds; the next
setpoint the drives can follow from the held one clears it.
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import threading
import time
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")

from binpick import keys
from binpick.msgs.v1 import robot_pb2  # noqa: E402
from binpick.service import ServiceFrame, add_common_args  # noqa: E402
from binpick.service.frame import tune_for_realtime  # noqa: E402
from binpick.transport import AliveWatcher  # noqa: E402
from sim import messages  # noqa: E402
from sim.commands import Command, GripperCommand, JointCommand  # noqa: E402
from sim.config import DriveLimits, EmulatorConfig, PhysicsConfig  # noqa: E402
from sim.depth import frame_step  # noqa: E402
from sim.outputs import DepthFrame, StepOutput  # noqa: E402
from sim.realtime import RealtimeRunner, SlipWatch  # noqa: E402
from sim.scenarios import SCENARIOS, build  # noqa: E402

log = logging.getLogger("binpick.sim")


class Inbox:
    """Commands from Zenoh callbacks (never blocking), taken by the stepping thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self.joint: dict[int, JointCommand] = {}
        self.latest_joint: JointCommand | None = None
        self.gripper: list[tuple[int, GripperCommand]] = []

    def on_robot_command(self, received) -> None:
        jc = messages.joint_command(received.msg)
        # a fault is left only when the command asks to (the controller's, after it planned again)
        jc = JointCommand(jc.step, jc.position_rad, jc.velocity_radps, reset_fault=bool(received.msg.reset_fault),
                          acceleration_radps2=jc.acceleration_radps2)
        with self._cond:
            if received.msg.HasField("gripper_action"):
                # carried in the joint command: applied in exactly the step it answers
                close = received.msg.gripper_action == robot_pb2.GripperCommand.CLOSE
                self.gripper.append((jc.step, GripperCommand(close=close)))
            self.joint[jc.step] = jc
            self.latest_joint = jc
            self._cond.notify_all()

    def on_gripper_command(self, received) -> None:
        with self._cond:
            self.gripper.append((int(received.msg.header.step), messages.gripper_command(received.msg)))

    def take_gripper(self, up_to_step: int | None) -> GripperCommand | None:
        with self._lock:
            ready = [g for s, g in self.gripper if up_to_step is None or s <= up_to_step]
            self.gripper = [(s, g) for s, g in self.gripper if not (up_to_step is None or s <= up_to_step)]
        return ready[-1] if ready else None

    def wait_joint(self, step: int, stop: threading.Event, on_silence=None, silence_s: float = 5.0) -> JointCommand | None:
        """Block until the command answering ``step`` is in; ``on_silence()`` after each silence_s without it."""
        t0 = time.monotonic()
        with self._cond:
            while step not in self.joint:
                if stop.is_set():
                    return None
                self._cond.wait(0.1)
                if time.monotonic() - t0 > silence_s:
                    log.warning("lockstep: no command answering step %d for %.0f s", step, silence_s)
                    if on_silence is not None:
                        self._cond.release()
                        try:
                            on_silence()
                        finally:
                            self._cond.acquire()
                    t0 = time.monotonic()
            jc = self.joint.pop(step)
            for s in [s for s in self.joint if s < step]:
                del self.joint[s]
            return jc

    def take_latest(self) -> JointCommand | None:
        with self._lock:
            jc, self.latest_joint = self.latest_joint, None
            self.joint.clear()
            return jc


class Publishers:
    def __init__(self, frame: ServiceFrame, camera, steps_per_s: int, depth_rate_hz: int):
        self.wrench = frame.publisher(keys.JR3_WRENCH)
        self.imu = frame.publisher(keys.ADIS_IMU)
        self.joints = frame.publisher(keys.JOINT_STATE)
        self.robot = frame.publisher(keys.ROBOT_STATE)
        self.gripper = frame.publisher(keys.GRIPPER_STATE)
        self.depth = frame.publisher(keys.KINECT_DEPTH)
        self.camera_info = frame.publisher(keys.KINECT_CAMERA_INFO)
        self.truth_parts = frame.publisher(keys.TRUTH_PARTS)
        self.truth_grasp = frame.publisher(keys.TRUTH_GRASP)
        self.camera = camera
        self.frame = frame
        self._next_truth_frame = 0
        self._schedule = (steps_per_s, depth_rate_hz)

    def step(self, o: StepOutput) -> None:
        self.frame.last_stamp_ns = o.stamp_ns
        self.wrench.put(messages.wrench_msg(o))
        self.imu.put(messages.imu_msg(o))
        self.joints.put(messages.joint_state_msg(o))
        self.robot.put(messages.robot_state_msg(o))
        self.gripper.put(messages.gripper_state_msg(o))
        self.truth_grasp.put(messages.truth_grasp_msg(o))
        if o.depth is not None:
            self.depth_frame(o.depth)
        # Part poses at the depth camera's schedule (also when frames are rendered in a thread).
        if o.step >= frame_step(self._next_truth_frame, *self._schedule):
            self.truth_parts.put(messages.truth_parts_msg(o))
            self._next_truth_frame += 1

    def depth_frame(self, f: DepthFrame) -> None:
        self.depth.put(messages.depth_msg(f))
        self.camera_info.put(messages.camera_info_msg(self.camera, f.stamp_ns))


def wait_for_services(frame: ServiceFrame, names: set[str]) -> bool:
    """Block until the named services are alive (so step 0 is not published to nobody)."""
    if not names:
        return True
    watcher = AliveWatcher(frame.session, frame.cell)
    try:
        while not frame.stop.is_set():
            if watcher.wait_for(names, 1.0):
                log.info("lockstep: %s alive", ", ".join(sorted(names)))
                frame.wait(0.5)  # let their subscriptions reach us
                return True
            log.info("lockstep: waiting for %s", ", ".join(sorted(names - watcher.alive())))
        return False
    finally:
        watcher.undeclare()


def run_lockstep(emu, pubs: Publishers, inbox: Inbox, frame: ServiceFrame, duration_s: float | None,
                 wait_for: set[str] = frozenset()) -> None:
    if not wait_for_services(frame, set(wait_for)):
        return

    def republish() -> None:
        # Only when the controller went silent (it missed the step, or joined late): the stream
        # then carries the step twice; a run that never stalls stays byte-identical.
        frame.stats.count("republished_steps")
        pubs.step(emu.last_output)

    pubs.step(emu.last_output)
    while not frame.stop.is_set():
        if duration_s is not None and emu.step_index * emu.cycle_s >= duration_s:
            break
        jc = inbox.wait_joint(emu.step_index, frame.stop, on_silence=republish)
        if jc is None:
            break
        o = emu.step(Command(jc, inbox.take_gripper(emu.step_index)))
        pubs.step(o)
        frame.stats.count("steps")
        if o.robot.fault.code:
            frame.stats.set_value("drive_faults", emu.n_faults)


class CameraStats:
    """The Kinect renderer's timings on the stats key: render and noise time per frame, the frame's
    age when it reaches the publisher (what vision's latency starts with), and frames dropped
    because the renderer was still busy with the last one."""

    def __init__(self, stats):
        self._stats = stats
        self._names = (("render_s", "depth_render_ms"), ("noise_s", "depth_noise_ms"), ("age_s", "depth_frame_age_ms"))
        self._seen = {attr: 0 for attr, _ in self._names}

    def update(self, emu) -> None:
        cam = emu.depth_camera
        if cam is None:
            return
        for attr, name in self._names:
            values = getattr(cam, attr, None)
            if values is None:
                continue
            tracker = self._stats.latency(name)
            for v in values[self._seen[attr]:]:
                tracker.add(1e3 * v)
            self._seen[attr] = len(values)
        self._stats.set_value("depth_frames_dropped", emu.depth_frames_dropped)

    def summary(self) -> str:
        parts = [f"{name} median {self._stats.latency(name).percentile(50):.1f}" for _, name in self._names]
        return ", ".join(parts) + f", dropped {int(self._stats.values.get('depth_frames_dropped', 0))}"


def run_realtime(emu, pubs: Publishers, inbox: Inbox, frame: ServiceFrame, duration_s: float | None,
                 max_catch_up_s: float = 0.016) -> None:
    tune_for_realtime()

    def source() -> Command:
        return Command(inbox.take_latest(), inbox.take_gripper(None))

    def sink(o: StepOutput) -> None:
        pubs.step(o)
        frame.stats.count("steps")
        if frame.stop.is_set():
            runner.stop()

    pubs.step(emu.last_output)
    # The scene's objects never become garbage: out of the collector's way, so a full collection
    # (tens of ms with MuJoCo, numpy and Zenoh objects about) does not stall a tick.
    gc.collect()
    gc.freeze()
    # A lag up to 16 ms is caught up with ticks back to back (the drives extrapolate through such a
    # burst); after a longer stall the grid restarts: a burst of 25 ticks would leave the controller
    # no time to answer them (measured: 16 ms gives a real-time factor of 0.99 with the whole cell, 6 ms 0.97).
    runner = RealtimeRunner(emu, source, sink, max_catch_up_s=max_catch_up_s)
    camera_stats = CameraStats(frame.stats)
    t_report = time.monotonic()
    slip = SlipWatch()
    chunk = 1.0
    while not frame.stop.is_set():
        left = None if duration_s is None else duration_s - runner.stats.sim_s
        stats = runner.run(chunk if left is None else min(chunk, left))
        warning = slip.update(stats)
        if warning:  # the machine is short of CPU: say so rather than let sim time slip unnoticed
            log.warning(warning)
        frame.stats.set_value("real_time_factor", stats.real_time_factor)
        frame.stats.set_value("real_time_factor_last_s", slip.factor)
        frame.stats.set_value("late_ticks", stats.late_ticks)
        frame.stats.set_value("commands_applied_late", emu.n_late_applied)
        frame.stats.set_value("commands_extrapolated", emu.n_extrapolated)
        frame.stats.set_value("drive_faults", emu.n_faults)
        camera_stats.update(emu)
        if time.monotonic() - t_report > 10.0:
            log.info("real-time factor %.3f, late ticks %d, max lag %.1f ms; %s", stats.real_time_factor,
                     stats.late_ticks, stats.max_lag_s * 1e3, camera_stats.summary())
            t_report = time.monotonic()
        if duration_s is not None and stats.sim_s >= duration_s - 1e-9:
            break
    log.info("done: %d steps, real-time factor %.3f, late ticks %d", runner.stats.steps,
             runner.stats.real_time_factor, runner.stats.late_ticks)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="binpick sim", description=__doc__.splitlines()[0])
    add_common_args(ap)
    ap.add_argument("--scenario", default="identical_metal", choices=SCENARIOS, help="(default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    ap.add_argument("--parts", type=int, default=None, help="parts in the pile (default: per scenario)")
    ap.add_argument("--objects", default=None, help="folder of .obj/.stl meshes (scenario 'user')")
    ap.add_argument("--scale", type=float, default=1.0, help="metres per unit of the --objects meshes (default: %(default)s)")
    ap.add_argument("--no-depth", action="store_true", help="do not render the Kinect")
    ap.add_argument("--depth-render", choices=("process", "thread"), default="process",
                    help="realtime: render the Kinect in a child process (own GIL) or a thread (default: %(default)s)")
    ap.add_argument("--rigid", action="store_true", help="rigid joints (no structural flexibility)")
    ap.add_argument("--max-command-age", type=int, default=25, metavar="STEPS",
                    help="realtime: a command answering a step at most this many steps back is still applied "
                         "(counted as late); lockstep always needs the current step (default: %(default)s)")
    ap.add_argument("--extrapolate-missing", type=int, default=25, metavar="STEPS",
                    help="realtime: with no new command, go on along the last one for up to this many steps, "
                         "then hold (default: %(default)s)")
    ap.add_argument("--max-catch-up-ms", type=float, default=16.0, metavar="MS",
                    help="realtime: catch up a lag up to this long with ticks back to back; after a longer stall "
                         "sim time slips instead (default: %(default)s)")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many sim seconds")
    ap.add_argument("--feeder-dwell", type=float, default=1.0, metavar="S",
                    help="the feeder's shuttle takes a part that has rested on the feeder this long, so the next one "
                         "finds the pins free; 0: the feeder keeps what is placed (default: %(default)s)")
    ap.add_argument("--wait-for", default="controller",
                    help="lockstep: comma-separated services to wait for before step 0, or 'none' (default: %(default)s)")
    a = ap.parse_args(argv)
    if a.objects and a.scenario != "user":
        a.scenario = "user"
    realtime = a.mode == "realtime"
    drive = DriveLimits(max_command_age_steps=max(0, a.max_command_age) if realtime else 0,
                        extrapolate_missing_steps=max(0, a.extrapolate_missing) if realtime else 0)
    cfg = EmulatorConfig(depth=not a.no_depth, physics=PhysicsConfig(flexible_joints=not a.rigid), drive=drive)
    with ServiceFrame.from_args("sim", a, ready_on_enter=False) as frame:
        log.info("building scenario %s seed %d (config %s)", a.scenario, a.seed, replace(cfg, seed=a.seed).config_hash())
        depth_mode = "sync" if a.mode == "lockstep" else ("process" if a.depth_render == "process" else "async")
        pubs_box: dict = {}
        emu = build(a.scenario, a.seed, cfg, n_parts=a.parts, objects_dir=a.objects, objects_scale=a.scale,
                    depth=depth_mode if cfg.depth else "off", feeder_dwell_s=a.feeder_dwell if a.feeder_dwell > 0 else None,
                    depth_sink=(lambda f: pubs_box["p"].depth_frame(f)) if depth_mode != "sync" else None)
        pubs = Publishers(frame, emu.cell.camera, emu.steps_per_s, emu.config.depth_rate_hz)
        pubs_box["p"] = pubs
        inbox = Inbox()
        frame.subscriber(keys.ROBOT_COMMAND, on_message=inbox.on_robot_command)
        frame.subscriber(keys.GRIPPER_COMMAND, on_message=inbox.on_gripper_command)
        log.info("%d parts in the bin; mode %s", len(emu.parts), a.mode)
        frame.ready()  # alive = the scene is built and commands are listened to
        try:
            if a.mode == "lockstep":
                names = set() if a.wait_for in ("", "none") else {n.strip() for n in a.wait_for.split(",") if n.strip()}
                run_lockstep(emu, pubs, inbox, frame, a.duration, names)
            else:
                run_realtime(emu, pubs, inbox, frame, a.duration, a.max_catch_up_ms / 1e3)
        finally:
            emu.close()
    return 0
