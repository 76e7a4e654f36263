"""``binpick bench faults``: a fault campaign against a running real-time cell.

Starts the cell as ``binpick demo`` does (the launcher's embedded router on loopback; the recorder,
the controller, vision and the MuJoCo emulator as processes in real time) and, once a first part is
placed, goes through the cases below one after another, each from the start of an attempt (a pose
in hand: the recovery is then the fault's, not the time a pile takes to yield its next pose). Each case is judged from what the cell
publishes and what its launcher reports (never from simulator truth):

  crashes        a service process that exited, other than by the campaign's own kill
  stalls         the launcher's stall watch (binpick/launch/progress.py) reported a service alive
                 but making no progress; the stall of a service the campaign itself stopped, while
                 it was stopped, is expected and left out (it is reported as stalls_expected)
  starved        reported beside the stalls, not failing a case: no progress while the service's
                 threads waited on the run queue for a CPU most of that time (the machine's load)
  messages_lost  messages the recorder received and could not keep (its stats key's
                 dropped_backlog, over the case; the files' metadata for the whole run)
  drive_faults   drive faults the emulator raised (its stats key's drive_faults, over the case)
  recovery_s     wall time from the fault to the first part placed after it (the controller's
                 attempt-end event "placed"); the case passes if it is under --max-recovery-s
  refused        malformed messages the services counted and dropped over the case

A case passes with 0 crashes, 0 stalls, 0 messages lost, 0 drive faults and a recovery under
--max-recovery-s. At the end every recording of the run is checked: finalised (a killed recorder's
file need only read up to its last chunk), what ``binpick info`` says of it (messages the recorder
dropped, sequence gaps, stamps that make no sense), and whether mcap's own reader decodes it.

If the controller ends its run (the bin is empty, or failures in a row) or the launcher gives up on
a service, the campaign stops that cell and starts a new one for the cases left. A case during which
the pile ended the run (no graspable part left) before a part was placed after the fault is run again
on the new cell, once; what its first try saw still counts. The cell is real
time: run the campaign on a quiet machine, not niced (the load average goes with the figures).

cases:
{cases}
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zenoh

from binpick import codec, contract, keys
from binpick.launch.deployment import parse_deployment
from binpick.launch.launcher import Launcher, State
from binpick.msgs.v1 import cycle_pb2, robot_pb2, stats_pb2, vision_pb2
from binpick.transport import TypedPublisher, TypedSubscriber, ZenohSettings, close_session, get, open_session

SERVICES = ("recorder", "controller", "vision", "sim")
# every key a service of the cell takes (the fuzz tests' list)
INPUTS = (keys.ROBOT_COMMAND, keys.GRIPPER_COMMAND, keys.KINECT_DEPTH, keys.KINECT_CAMERA_INFO, keys.VISION_REQUEST,
          keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE, keys.ROBOT_STATE, keys.GRIPPER_STATE, keys.VISION_RESULT)
FOXGLOVE_KEYS = tuple(t for t in keys.TOPICS if t.msg_type.DESCRIPTOR.full_name.startswith("foxglove.") and not t.truth)
# a placed event stamped this far before the fault comes from a restarted emulator's clock
NEW_CLOCK_NS = 10_000_000_000
_EDGE_START = cycle_pb2.CycleEvent.START
_EDGE_END = cycle_pb2.CycleEvent.END
_EDGE_INSTANT = cycle_pb2.CycleEvent.INSTANT


# ------------------------------------------------------------------ observing the cell

class StatsPoller:
    """Each service's stats key, polled on a thread of its own (a busy emulator answers in about a
    second: it must not hold up the others); counters and values summed over the service's restarts
    (a restarted service's counters start from 0: its uptime going back tells)."""

    def __init__(self, session: zenoh.Session, cell: str, services=SERVICES, period_s: float = 0.5, timeout_s: float = 10.0):
        self._session, self._cell, self._period_s, self._timeout_s = session, cell, period_s, timeout_s
        self._services = services
        self._lock = threading.Lock()
        self._base: dict[str, dict[str, float]] = {s: {} for s in services}
        self._last: dict[str, tuple[float, dict[str, float]]] = {}
        self._asked: dict[str, float] = {}  # when the newest answer's query went out (monotonic)
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._run, args=(s,), name=f"bench-stats-{s}", daemon=True) for s in services]
        for t in self._threads:
            t.start()

    def _run(self, service: str) -> None:
        key = keys.stats_key(service, self._cell)
        while not self._stop.is_set():
            asked = time.monotonic()
            try:
                replies = get(self._session, key, timeout_s=self._timeout_s)
            except Exception:  # the session closing
                return
            for reply in replies:
                if reply.ok is None:
                    continue
                try:
                    msg = codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes())
                except Exception:
                    continue
                figures = {**{k: float(v) for k, v in msg.counters.items()}, **{k: float(v) for k, v in msg.values.items()}}
                with self._lock:
                    last = self._last.get(service)
                    if last is not None and msg.uptime_s < last[0]:  # a new process: keep what the old one counted
                        base = self._base[service]
                        for k, v in last[1].items():
                            base[k] = base.get(k, 0.0) + v
                    self._last[service] = (msg.uptime_s, figures)
                    self._asked[service] = asked
            self._stop.wait(self._period_s)

    def fresh(self, since: float, timeout_s: float = 15.0, services: tuple[str, ...] | None = None) -> bool:
        """Wait until every service (or those named) has answered a query sent after ``since``;
        False if one did not."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if all(self._asked.get(s, -1.0) > since for s in services or self._services):
                    return True
            time.sleep(0.05)
        return False

    def current(self, service: str) -> dict[str, float]:
        """The newest figures of the service's running process (for gauges such as queue_backlog)."""
        with self._lock:
            return dict(self._last.get(service, (0.0, {}))[1])

    def totals(self) -> dict[str, dict[str, float]]:
        """Per service, every figure summed over its processes so far (for counters)."""
        with self._lock:
            out = {}
            for service in self._services:
                figures = dict(self._base[service])
                for k, v in self._last.get(service, (0.0, {}))[1].items():
                    figures[k] = figures.get(k, 0.0) + v
                out[service] = figures
            return out

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=self._timeout_s + 1.0)


def _delta(after: dict[str, dict[str, float]], before: dict[str, dict[str, float]], service: str, name: str) -> float:
    return after.get(service, {}).get(name, 0.0) - before.get(service, {}).get(name, 0.0)


@dataclass
class CycleLog:
    """The controller's cycle events as they arrive (monotonic wall time)."""

    placed: list[float] = field(default_factory=list)
    placed_stamps_ns: list[int] = field(default_factory=list)  # the events' own (sim time) stamps
    attempts: list[tuple[float, str]] = field(default_factory=list)
    attempt_starts: list[float] = field(default_factory=list)
    drive_fault_events: list[float] = field(default_factory=list)
    run_ended: tuple[float, str] | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_event(self, received) -> None:
        now, msg = time.monotonic(), received.msg
        with self.lock:
            if msg.phase == "attempt" and msg.edge == _EDGE_START:
                self.attempt_starts.append(now)
            elif msg.phase == "attempt" and msg.edge == _EDGE_END:
                self.attempts.append((now, msg.detail))
                if msg.detail == "placed":
                    self.placed.append(now)
                    self.placed_stamps_ns.append(int(msg.header.stamp_ns))
            elif msg.phase == "run" and msg.edge == _EDGE_INSTANT and msg.detail.startswith("drive fault"):
                self.drive_fault_events.append(now)
            elif msg.phase == "run" and msg.edge == _EDGE_END:
                self.run_ended = (now, msg.detail)

    def first_placed_after(self, t: float, stamp_ns: int | None = None) -> float | None:
        """When the first part placed after ``t`` was reported. With ``stamp_ns`` (the emulator's sim
        time at ``t``), a report that arrived after ``t`` but was sent before it (late, on a loaded
        machine) does not count; a stamp far below it is a new emulator's clock, which does."""
        with self.lock:
            stamps = self.placed_stamps_ns if len(self.placed_stamps_ns) == len(self.placed) else [None] * len(self.placed)
            for p, s in zip(self.placed, stamps):
                if p <= t:
                    continue
                if stamp_ns is None or s is None or s > stamp_ns or s < stamp_ns - NEW_CLOCK_NS:
                    return p
            return None


class Cell:
    """One real-time cell as ``binpick demo`` deploys it, and the campaign's session in it."""

    def __init__(self, args: argparse.Namespace, run_dir: Path, log: Callable[[str], None],
                 interrupted: threading.Event | None = None):
        from experiments import demo

        self.interrupted = interrupted or threading.Event()
        self.cell = args.cell
        self.run_dir = run_dir
        self.endpoint = f"tcp/127.0.0.1:{demo.free_port()}"
        ns = argparse.Namespace(lockstep=False, program=args.program, sequential=False, set=list(args.set), scenario=args.scenario,
                                seed=args.seed, parts=args.parts, objects=None, scale=1.0, no_record=False, foxglove=None,
                                cell=args.cell)
        self.launcher = Launcher(parse_deployment(demo.deployment(ns, self.endpoint)), run_dir=run_dir, out=log)
        self.session = None
        self.cycles = CycleLog()
        self.stats: StatsPoller | None = None
        self._subs: list = []
        self._latest: dict[str, object] = {}
        self._latest_payload: dict[str, bytes] = {}
        self._pubs: dict[str, TypedPublisher] = {}

    def start(self) -> None:
        self.launcher.start()
        self.session = open_session(ZenohSettings(connect=(self.endpoint,)))
        self._subs.append(TypedSubscriber(self.session, keys.CYCLE_EVENTS.key(self.cell), keys.CYCLE_EVENTS,
                                          on_message=self.cycles.on_event))
        # the newest sample of every input key, without Python on Zenoh's threads (a one-slot ring)
        for topic in INPUTS:
            self._latest[topic.suffix] = self.session.declare_subscriber(topic.key(self.cell), zenoh.handlers.RingChannel(1))
        self.stats = StatsPoller(self.session, self.cell)
        for topic in INPUTS + FOXGLOVE_KEYS:  # declared now: a case's bytes go out at once, none before a route exists
            self._pubs[topic.suffix] = TypedPublisher(self.session, topic, self.cell)
        time.sleep(0.5)

    def poll(self) -> None:
        self.launcher.poll()

    def wait(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Supervise for ``seconds`` or until ``until()`` (or the campaign's Ctrl-C); True if ``until`` came true."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not self.interrupted.is_set():
            self.poll()
            if until is not None and until():
                return True
            time.sleep(0.02)
        return False

    def latest_payload(self, topic: keys.Topic) -> bytes | None:
        sub = self._latest[topic.suffix]
        while True:
            sample = sub.try_recv()
            if sample is None:
                break
            self._latest_payload[topic.suffix] = sample.payload.to_bytes()
        return self._latest_payload.get(topic.suffix)

    def now_step(self) -> tuple[int, int]:
        """(step, stamp_ns) of the emulator's newest robot state, (0, 0) before any."""
        payload = self.latest_payload(keys.ROBOT_STATE)
        if payload is None:
            return 0, 0
        msg = robot_pb2.RobotState.FromString(payload)
        return int(msg.header.step), int(msg.header.stamp_ns)

    def publisher(self, topic: keys.Topic) -> TypedPublisher:
        pub = self._pubs.get(topic.suffix)
        if pub is None:
            pub = self._pubs[topic.suffix] = TypedPublisher(self.session, topic, self.cell)
            time.sleep(0.3)  # its declaration reaches the services before the first sample
        return pub

    def inject(self, topic: keys.Topic, payload: bytes) -> None:
        """A fuzzing client's sample: bytes with no binpick attachment (no sequence of ours)."""
        self.publisher(topic).put_raw(payload, None)

    def pid(self, service: str) -> int | None:
        run = self.launcher.runs[service]
        return run.process.pid if run.process.running else None

    def all_alive(self) -> bool:
        return all(run.state == State.ALIVE for run in self.launcher.runs.values())

    @property
    def usable(self) -> bool:
        return self.launcher.failed is None and self.cycles.run_ended is None

    def recordings(self) -> list[Path]:
        """demo.mcap, then demo.1.mcap, demo.2.mcap, ... (a restarted recorder's files), in order."""
        def order(path: Path) -> int:
            middle = path.name[len("demo"):-len(".mcap")].strip(".")
            return int(middle) if middle.isdigit() else 0
        return sorted(self.run_dir.glob("demo*.mcap"), key=order)

    def stop_sources(self, drain_timeout_s: float) -> dict:
        """Stop every service but the recorder (as the launcher would, SIGINT first), then give the
        recorder up to ``drain_timeout_s`` to write what it is behind by: the campaign's own end
        should not count as messages lost. Returns the backlog then and how long it took."""
        d = self.launcher.deployment
        grace = (d.shutdown.sigint_grace_s, d.shutdown.sigterm_grace_s)
        for name in ("sim", "vision", "controller"):
            run = self.launcher.runs[name]
            if run.process.running:
                run.process.begin_stop(time.monotonic(), grace)
            self.wait(sum(grace) + 2.0, lambda: not run.process.running)
        t = time.monotonic()
        self.stats.fresh(t, services=("recorder",))
        backlog = int(self.stats.current("recorder").get("queue_backlog", 0))
        drained = self.wait(drain_timeout_s, lambda: self.stats.fresh(time.monotonic(), timeout_s=5.0, services=("recorder",))
                            and self.stats.current("recorder").get("queue_backlog", 0) == 0)
        return {"recorder_backlog_at_stop": backlog, "drained": drained, "drain_s": round(time.monotonic() - t, 1)}

    def stop(self) -> None:
        if self.stats is not None:
            self.stats.close()
        for sub in self._subs:
            sub.undeclare()
        for sub in self._latest.values():
            try:
                sub.undeclare()
            except Exception:
                pass
        for pub in self._pubs.values():
            pub.undeclare()
        if self.session is not None:
            close_session(self.session)
            self.session = None
        self.launcher.stop()


# ------------------------------------------------------------------ the cases

@dataclass
class Fault:
    """What a case did: when it began and ended, the service it killed or stopped, what it sent."""

    t0: float
    t1: float
    target: str | None = None
    stamp_ns: int | None = None  # the emulator's sim time when it began (its newest robot state)
    killed_pid: int | None = None
    stopped: bool = False
    sent: int = 0
    note: str = ""


def _rng(args: argparse.Namespace, name: str) -> np.random.Generator:
    return np.random.default_rng([args.seed, sum(name.encode())])


def case_command_3_positions(cell: Cell, args) -> Fault:
    step, stamp = cell.now_step()
    cmd = robot_pb2.RobotCommand(position_rad=[0.0, -0.5, 1.0], velocity_radps=[0.0] * 6)
    cmd.header.step, cmd.header.stamp_ns = step, stamp
    t0 = time.monotonic()
    cell.inject(keys.ROBOT_COMMAND, codec.encode(cmd))
    return Fault(t0, time.monotonic(), sent=1)


def case_depth_step_1281(cell: Cell, args) -> Fault:
    from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

    _, stamp = cell.now_step()
    height = 480
    img = RawImage(width=640, height=height, step=1281, encoding="16UC1", frame_id="kinect", data=bytes(1281 * height))
    codec.set_stamp_ns(img, stamp)
    t0 = time.monotonic()
    cell.inject(keys.KINECT_DEPTH, codec.encode(img))
    return Fault(t0, time.monotonic(), sent=1)


def _random_bytes_on(cell: Cell, args, case: str, topics) -> Fault:
    """``args.repeats`` rounds of 1-399 random bytes on each of ``topics``, 10 ms apart (seeded by case)."""
    rng = _rng(args, case)
    t0, sent = time.monotonic(), 0
    for _ in range(args.repeats):
        for topic in topics:
            cell.inject(topic, rng.bytes(int(rng.integers(1, 400))))
            sent += 1
        time.sleep(0.01)
    return Fault(t0, time.monotonic(), sent=sent)


def case_foxglove_random_bytes(cell: Cell, args) -> Fault:
    return _random_bytes_on(cell, args, "foxglove_random_bytes", FOXGLOVE_KEYS)


def case_random_bytes_every_input(cell: Cell, args) -> Fault:
    return _random_bytes_on(cell, args, "random_bytes_every_input", INPUTS)


def case_truncated_payloads(cell: Cell, args) -> Fault:
    """The newest real payload of each input key cut short (every tenth of its length)."""
    cut = {}
    for topic in INPUTS:
        payload = cell.latest_payload(topic)
        if payload is None or len(payload) < 2:
            msg = topic.msg_type()
            if "header" in msg.DESCRIPTOR.fields_by_name:
                msg.header.stamp_ns = cell.now_step()[1]
            payload = codec.encode(msg) + b"\x0a"  # a field tag with nothing after it
        cut[topic.suffix] = (topic, payload)
    t0, sent = time.monotonic(), 0
    for k in range(1, 10):
        for topic, payload in cut.values():
            n = max(1, len(payload) * k // 10)
            if n < len(payload):
                cell.inject(topic, payload[:n])
                sent += 1
        time.sleep(0.01)
    return Fault(t0, time.monotonic(), sent=sent)


def case_vision_request_flood(cell: Cell, args) -> Fault:
    """Well-formed pose requests from a second client at --flood-hz for --flood-s."""
    pub = cell.publisher(keys.VISION_REQUEST)
    t0, sent = time.monotonic(), 0
    period = 1.0 / args.flood_hz
    payload = b""
    while time.monotonic() - t0 < args.flood_s:
        if sent % 200 == 0:  # a fresh stamp now and then: encoding each request would cap the rate well below 3 kHz
            step, stamp = cell.now_step()
            req = vision_pb2.GripperPoseRequest(n_frames=1, grasp_type=vision_pb2.OUTER)
            req.header.step, req.header.stamp_ns = step, stamp
            payload = codec.encode(req)
        pub.put_raw(payload, None)
        sent += 1
        target = t0 + sent * period
        if sent % 500 == 0:
            cell.poll()
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return Fault(t0, time.monotonic(), sent=sent, note=f"{sent / max(1e-9, time.monotonic() - t0):.0f} requests/s")


def case_command_stamp_2_64(cell: Cell, args) -> Fault:
    step, _ = cell.now_step()
    payload = cell.latest_payload(keys.ROBOT_STATE)
    q = list(robot_pb2.RobotState.FromString(payload).commanded_position_rad) if payload else []
    cmd = robot_pb2.RobotCommand(position_rad=q if len(q) == 6 else [0.0] * 6)
    cmd.header.step, cmd.header.stamp_ns = step, 2**64 - 1
    t0 = time.monotonic()
    cell.inject(keys.ROBOT_COMMAND, codec.encode(cmd))
    return Fault(t0, time.monotonic(), sent=1)


def _kill(service: str) -> Callable[[Cell, argparse.Namespace], Fault]:
    def run(cell: Cell, args) -> Fault:
        pid = cell.pid(service)
        t0 = time.monotonic()
        if pid is not None:
            os.kill(pid, signal.SIGKILL)  # the service's process alone, as the OOM killer or a crash would
        return Fault(t0, time.monotonic(), target=service, killed_pid=pid)
    return run


def _stop(service: str, seconds: float) -> Callable[[Cell, argparse.Namespace], Fault]:
    def run(cell: Cell, args) -> Fault:
        pid = cell.pid(service)
        t0 = time.monotonic()
        if pid is None:
            return Fault(t0, t0, target=service, note="not running")
        os.killpg(pid, signal.SIGSTOP)  # its whole group (the emulator's renderer too), as a paused VM would
        try:
            cell.wait(seconds)
        finally:
            os.killpg(pid, signal.SIGCONT)
        return Fault(t0, time.monotonic(), target=service, stopped=True)
    return run


@dataclass(frozen=True)
class Case:
    name: str
    help: str
    run: Callable[[Cell, argparse.Namespace], Fault]


def case_baseline(cell: Cell, args) -> Fault:
    t0 = time.monotonic()
    return Fault(t0, t0, note="no fault")


CASES: tuple[Case, ...] = (
    Case("baseline", "no fault: the cell as it runs, judged the same way (what the machine's load alone does)", case_baseline),
    Case("command_3_positions", "robot/command with 3 positions instead of 6, at the current step (was: the emulator crashed)",
         case_command_3_positions),
    Case("depth_step_1281", "a depth RawImage of 640 x 480 whose step is 1281, not 2 x width (was: vision crashed)",
         case_depth_step_1281),
    Case("foxglove_random_bytes", "random bytes on every Foxglove-typed key, --repeats times (was: the recorder crashed)",
         case_foxglove_random_bytes),
    Case("random_bytes_every_input", "random bytes on all 11 keys the services take, --repeats times",
         case_random_bytes_every_input),
    Case("truncated_payloads", "each input key's newest real payload cut at every tenth of its length",
         case_truncated_payloads),
    Case("command_stamp_2_64", "a robot/command stamped 2^64 - 1 ns (was: binpick info reported 584 years)",
         case_command_stamp_2_64),
    Case("vision_request_flood", "well-formed vision/request from a second client at --flood-hz for --flood-s "
         "(was: the recorder's queue grew to 137k and its token vanished)", case_vision_request_flood),
    Case("stop_controller_0.2s", "SIGSTOP of the controller for 0.2 s, then SIGCONT", _stop("controller", 0.2)),
    Case("stop_controller_2s", "SIGSTOP of the controller for 2 s, then SIGCONT", _stop("controller", 2.0)),
    Case("stop_vision_2s", "SIGSTOP of vision for 2 s", _stop("vision", 2.0)),
    Case("stop_recorder_2s", "SIGSTOP of the recorder for 2 s (the 500 Hz streams block on a full link)", _stop("recorder", 2.0)),
    Case("stop_sim_0.2s", "SIGSTOP of the emulator (and its renderer) for 0.2 s", _stop("sim", 0.2)),
    Case("kill_vision", "SIGKILL of vision; the launcher restarts it", _kill("vision")),
    Case("kill_recorder", "SIGKILL of the recorder; it restarts into a new file, the killed one reads to its last chunk",
         _kill("recorder")),
    Case("kill_controller", "SIGKILL of the controller; the new one re-reads the arm and resumes", _kill("controller")),
    Case("kill_sim", "SIGKILL of the emulator (a new pile: it starts over from its seed; was: the controller never "
         "commanded the new one)", _kill("sim")),
)


def select_cases(text: str | None) -> list[Case]:
    """``--cases``: names or shell patterns, comma-separated; all cases if empty."""
    if not text:
        return list(CASES)
    chosen: list[Case] = []
    for pattern in (p.strip() for p in text.split(",") if p.strip()):
        hits = [c for c in CASES if fnmatch.fnmatchcase(c.name, pattern)]
        if not hits:
            raise SystemExit(f"binpick bench faults: no case matches {pattern!r}; cases: {', '.join(c.name for c in CASES)}")
        chosen += [c for c in hits if c not in chosen]
    return chosen


# ------------------------------------------------------------------ judging

def judge(case: Case, fault: Fault, cell: Cell, before: dict, after: dict, t_end: float, max_recovery_s: float,
          load1: float) -> dict:
    """One case's figures, from the launcher's events, the stats keys and the cycle events."""
    t0 = cell.launcher.t0_s
    events = [e for e in cell.launcher.events if fault.t0 <= t0 + e.t_s <= t_end]
    crashes, expected_exit, restarted_for_stall = [], False, set()
    for e in cell.launcher.events:
        if e.kind == "stall_restart":
            restarted_for_stall.add(e.service)
        if e.kind != "crashed":
            continue
        if e.service in restarted_for_stall:  # the launcher stopped it for a stall: a stall (counted below), no crash
            restarted_for_stall.discard(e.service)
            continue
        if not fault.t0 <= t0 + e.t_s <= t_end:
            continue
        if (fault.killed_pid is not None and e.service == fault.target and e.data.get("code") == -signal.SIGKILL
                and not expected_exit):
            expected_exit = True  # the campaign's own kill
            continue
        crashes.append(f"{e.service}: {e.text.splitlines()[0]}")
    stalls, stalls_expected = [], 0
    # no progress while its threads waited for a CPU: the machine's share, reported beside the stalls
    starved = [f"{e.service} {e.kind}: {e.text}" for e in events if e.kind == "starved" and fault.t0 <= t0 + e.t_s <= t_end]
    for e in events:
        if e.kind not in ("stalled", "stall_restart", "token_lost"):
            continue
        # the stopped service's stall is the case itself; stopped 2 s, the launcher restarts it, as it must
        # after 2 s without progress (binpick/launch/progress.py RESTART_S)
        if fault.stopped and e.service == fault.target and t0 + e.t_s <= fault.t1 + 0.5:
            stalls_expected += 1
            continue
        stalls.append(f"{e.service} {e.kind}: {e.text}")
    placed = cell.cycles.first_placed_after(fault.t0, fault.stamp_ns)
    recovery = None if placed is None else placed - fault.t0
    refused = {s: int(_delta(after, before, s, "dropped_malformed")) for s in ("sim", "vision", "controller")}
    refused["recorder"] = int(_delta(after, before, "recorder", "malformed"))  # kept verbatim, marked malformed
    with cell.cycles.lock:
        controller_faults = sum(1 for t in cell.cycles.drive_fault_events if fault.t0 <= t <= t_end)
        attempts = [d for t, d in cell.cycles.attempts if fault.t0 <= t <= t_end]
    row = {
        "case": case.name, "sent": fault.sent, "note": fault.note,
        "crashes": len(crashes), "crash_lines": crashes,
        "stalls": len(stalls), "stall_lines": stalls, "stalls_expected": stalls_expected,
        "starved": len(starved), "starved_lines": starved,
        "messages_lost": int(_delta(after, before, "recorder", "dropped_backlog")),
        # the emulator's count, or what the controller reported if more (a stats reply that came late)
        "drive_faults": max(int(_delta(after, before, "sim", "drive_faults")), controller_faults),
        "drive_faults_emulator_stats": int(_delta(after, before, "sim", "drive_faults")),
        "drive_faults_controller_saw": controller_faults,
        "recovery_s": None if recovery is None else round(recovery, 3),
        "refused": refused,
        "attempts": attempts,
        "restarts": {s: sum(1 for e in events if e.service == s and e.kind == "started" and e.data.get("restart")) for s in SERVICES},
        "load_average_1min": load1,
    }
    row["passed"] = (row["crashes"] == 0 and row["stalls"] == 0 and row["messages_lost"] == 0 and row["drive_faults"] == 0
                     and recovery is not None and recovery < max_recovery_s)
    return row


def check_recording(path: Path, finalised_expected: bool) -> dict:
    """``binpick info``'s figures of one file, and whether mcap's own reader (with mcap-protobuf)
    decodes every message of it (malformed channels, kept verbatim, are read but not decoded)."""
    from mcap.reader import NonSeekingReader, make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from services.recorder import channels
    from services.recorder.info import inspect_recording

    info = inspect_recording(path)
    out = {"path": str(path), "finalised": info.finalised, "complete": info.complete, "note": info.note,
           "messages": info.message_count, "recorder_dropped": info.recorder_dropped,
           "messages_missing": info.messages_missing, "stamps_flagged": info.stamps_flagged,
           "duration_s": round(info.duration_s, 3), "wall_duration_s": round(info.wall_duration_s, 3)}
    decoded = malformed = 0
    error = None
    factory = DecoderFactory()
    decoders: dict[int, Callable] = {}
    try:
        with open(path, "rb") as f:
            # a finalised file through its summary; a killed recorder's file has none: record by record
            reader = make_reader(f) if info.finalised else NonSeekingReader(f)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channels.is_malformed(channel.metadata):
                    malformed += 1
                    continue
                decoder = decoders.get(channel.id)
                if decoder is None:
                    decoder = decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                decoder(message.data)
                decoded += 1
    except Exception as exc:  # a killed recorder's file ends inside a chunk: mcap's reader stops there
        error = f"{type(exc).__name__}: {exc}"
    out.update(mcap_decoded=decoded, mcap_malformed_kept=malformed, mcap_error=error)
    if finalised_expected:
        out["ok"] = info.finalised and error is None and decoded + malformed == info.message_count
    else:  # a killed recorder's file: what mcap reads is what binpick's reader reads, whole chunks
        out["ok"] = decoded + malformed == info.message_count and info.message_count > 0
    return out


# ------------------------------------------------------------------ the campaign

class Campaign:
    def __init__(self, args: argparse.Namespace, root: Path):
        self.args = args
        self.root = root
        self.cells: list[Cell] = []
        self.stops: list[dict] = []  # how far behind each cell's recorder was when the campaign stopped it
        self.interrupted = threading.Event()
        self.cell: Cell | None = None
        root.mkdir(parents=True, exist_ok=True)
        self._log = open(root / "bench.log", "a", buffering=1)

    def log(self, line: str) -> None:
        self._log.write(line + "\n")
        if self.args.verbose:
            print(line, flush=True)

    def say(self, line: str) -> None:
        print(line, flush=True)
        self._log.write(line + "\n")

    def ready_cell(self) -> Cell:
        """The running cell, or a new one once the last one's run ended; every service alive and a
        part placed before the next case."""
        if self.cell is not None and not self.cell.usable:
            why = self.cell.launcher.failed or self.cell.cycles.run_ended[1]
            self.say(f"  the cell's run is over ({why}): a new cell for the cases left")
            try:
                self.stops.append({"cell": str(self.cell.run_dir), **self.cell.stop_sources(self.args.drain_timeout_s)})
            finally:
                self.cell.stop()
            self.cell = None
        if self.cell is None:
            run_dir = self.root / f"cell{len(self.cells)}"
            self.cell = Cell(self.args, run_dir, self.log, self.interrupted)
            self.cells.append(self.cell)
            t = time.monotonic()
            self.cell.start()
            self.say(f"  cell {run_dir} up in {time.monotonic() - t:.1f} s; waiting for its first placed part")
            if not self.cell.wait(self.args.first_part_timeout_s, lambda: bool(self.cell.cycles.placed) or not self.cell.usable):
                raise RuntimeError(f"no part placed within {self.args.first_part_timeout_s:g} s of the cell's start")
            if not self.cell.usable:
                raise RuntimeError("the new cell's run ended before a part was placed")
        if not self.cell.wait(30.0, self.cell.all_alive) and not self.cell.all_alive():
            self.say("  not every service came back alive within 30 s")
        return self.cell

    def run_case(self, case: Case) -> dict:
        """One case, from the start of an attempt; again on a new cell (once) when the pile, not the
        fault, ended the run before a part was placed after it."""
        row = self._run_case_once(case)
        if row["recovery_s"] is None and row.get("run_ended_by_pile"):
            first = row
            self.say(f"  {case.name}: the pile ended the run before a part was placed after the fault; again on a new cell")
            row = self._run_case_once(case)
            row["notes"].append(f"run again: in {first['cell']} the pile ended the run ({first['run_ended_by_pile']}) "
                                "before a part was placed after the fault")
            row["first_try"] = {k: first[k] for k in ("crashes", "stalls", "starved", "messages_lost", "drive_faults", "cell")}
            for k in ("crashes", "stalls", "starved", "messages_lost", "drive_faults"):  # what the first try saw still counts
                row[k] += first[k]
            for k in ("crash_lines", "stall_lines", "starved_lines"):
                row[k] = first[k] + row[k]
            row["passed"] = row["passed"] and first["crashes"] == first["stalls"] == first["messages_lost"] == first["drive_faults"] == 0
        return row

    def at_attempt_start(self) -> Cell:
        """The running cell once an attempt starts (a pose in hand), so that every case meets the cell
        in the same state and its recovery is the fault's, not the time the pile takes to yield a
        pose (two pushes take 12 s); a new cell if the run ends while waiting."""
        for _ in range(3):
            cell = self.ready_cell()
            t = time.monotonic()
            if cell.wait(self.args.attempt_timeout_s, lambda: any(s > t for s in cell.cycles.attempt_starts) or not cell.usable) \
                    and cell.usable:
                return cell
            if cell.usable:
                raise RuntimeError(f"no attempt started within {self.args.attempt_timeout_s:g} s")
        raise RuntimeError("three cells in a row ended their runs before an attempt started")

    def _run_case_once(self, case: Case) -> dict:
        cell = self.at_attempt_start()
        cell.stats.fresh(time.monotonic())
        before = cell.stats.totals()
        load1 = os.getloadavg()[0]
        stamp_ns = cell.now_step()[1] or None
        fault = case.run(cell, self.args)
        fault.stamp_ns = stamp_ns
        cell.wait(self.args.recovery_timeout_s,
                  lambda: cell.cycles.first_placed_after(fault.t0, stamp_ns) is not None or not cell.usable)
        cell.wait(self.args.settle_s)  # a late crash, stall or drive fault still belongs to this case
        cell.wait(1.1)  # the emulator's stats carry its faults once a second
        t_end = time.monotonic()
        fresh = cell.stats.fresh(t_end)
        row = judge(case, fault, cell, before, cell.stats.totals(), t_end, self.args.max_recovery_s, load1)
        row["notes"] = [] if fresh else ["a service's stats did not come fresh after the case: its figures may be short"]
        row["recorder_backlog"] = int(cell.stats.current("recorder").get("queue_backlog", 0))  # samples the recorder is behind by
        row["cell"] = str(cell.run_dir)
        ended = cell.cycles.run_ended
        pile_ended = ended is not None and cell.launcher.failed is None and "in a row" not in ended[1]
        row["run_ended_by_pile"] = ended[1] if pile_ended else None
        return row

    def close(self) -> list[dict]:
        if self.cell is not None:
            try:
                self.stops.append({"cell": str(self.cell.run_dir), **self.cell.stop_sources(self.args.drain_timeout_s)})
            finally:
                self.cell.stop()
                self.cell = None
        recordings = []
        for cell in self.cells:
            files = cell.recordings()
            for i, path in enumerate(files):
                # the recorder restarts into demo.1.mcap, ...: every file but the last was killed
                recordings.append(check_recording(path, finalised_expected=i == len(files) - 1))
        self._log.close()
        return recordings


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.1f}" if isinstance(v, float) else str(v)


def table(rows: list[dict]) -> str:
    head = ("case", "crashes", "stalls", "lost", "drive faults", "recovery s", "refused", "restarts", "load", "ok")
    lines = []
    for r in rows:
        restarts = ",".join(f"{s}" for s, n in r.get("restarts", {}).items() if n) or "-"
        lines.append((r["case"], _fmt(r.get("crashes")), _fmt(r.get("stalls")), _fmt(r.get("messages_lost")),
                      _fmt(r.get("drive_faults")), _fmt(r.get("recovery_s")), _fmt(sum(r.get("refused", {}).values())),
                      restarts, f"{r.get('load_average_1min', 0):.1f}", "yes" if r.get("passed") else "NO"))
    widths = [max(len(h), *(len(line[i]) for line in lines)) for i, h in enumerate(head)] if lines else [len(h) for h in head]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([fmt.format(*head), fmt.format(*("-" * w for w in widths))] + [fmt.format(*line) for line in lines])


def _commit() -> str:
    try:
        sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def parser() -> argparse.ArgumentParser:
    doc = __doc__.format(cases="\n".join(f"  {c.name:26s} {c.help}" for c in CASES))
    p = argparse.ArgumentParser(prog="binpick bench faults", description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", help="comma-separated case names or patterns (e.g. 'kill_*,command_*'; default: all, in the order above)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("--scenario", default="all_mixed", help="pile (default: %(default)s)")
    p.add_argument("--parts", type=int, default=15, help="parts in the pile (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="pile seed and the seed of the random payloads (default: %(default)s)")
    p.add_argument("--program", default="unknown-objects", help="controller program (default: %(default)s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a controller setting")
    p.add_argument("--cell", default="faults", help="cell name (default: %(default)s)")
    p.add_argument("--repeats", type=int, default=20, help="rounds of random bytes per key (default: %(default)s)")
    p.add_argument("--flood-hz", type=float, default=3000.0, help="vision/request flood rate (default: %(default)s)")
    p.add_argument("--flood-s", type=float, default=3.0, help="vision/request flood duration (default: %(default)s)")
    p.add_argument("--max-recovery-s", type=float, default=10.0, help="a case passes if a part is placed within this (default: %(default)s)")
    p.add_argument("--recovery-timeout-s", type=float, default=45.0, help="wait this long for a part after a fault (default: %(default)s)")
    p.add_argument("--attempt-timeout-s", type=float, default=60.0,
                   help="each case starts when an attempt starts; wait this long for one (default: %(default)s)")
    p.add_argument("--settle-s", type=float, default=1.0, help="watch this long after the part before judging (default: %(default)s)")
    p.add_argument("--first-part-timeout-s", type=float, default=180.0, help="a new cell must place a part within this (default: %(default)s)")
    p.add_argument("--drain-timeout-s", type=float, default=120.0,
                   help="at the end, the cell's sources stopped, wait this long for the recorder to catch up (default: %(default)s)")
    p.add_argument("--run-root", type=Path, default=None, help="folder for the cells' runs (default: runs/bench_faults_<time>)")
    p.add_argument("--out", type=Path, default=Path("out/bench_faults.json"), help="(default: %(default)s)")
    p.add_argument("-v", "--verbose", action="store_true", help="print the launchers' lines too (always in <run root>/bench.log)")
    return p


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    cases = select_cases(args.cases)
    if args.list:
        for c in CASES:
            print(f"{c.name:26s} {c.help}")
        return 0
    os.environ.setdefault("MUJOCO_GL", "egl")
    root = args.run_root or Path("runs") / time.strftime("bench_faults_%Y%m%d_%H%M%S")
    commit = _commit()
    load_start = os.getloadavg()
    print(f"binpick bench faults: {len(cases)} cases on commit {commit}, load average {load_start[0]:.2f} {load_start[1]:.2f} "
          f"{load_start[2]:.2f}; runs in {root}", flush=True)
    campaign = Campaign(args, root)
    rows: list[dict] = []
    t_start = time.monotonic()
    signal.signal(signal.SIGINT, lambda *_: campaign.interrupted.set())
    try:
        for case in cases:
            if campaign.interrupted.is_set():
                break
            try:
                row = campaign.run_case(case)
            except Exception as exc:  # a cell that does not come up: the case cannot be judged
                row = {"case": case.name, "error": f"{type(exc).__name__}: {exc}", "passed": False}
                campaign.say(f"  {case.name}: {row['error']}")
                if campaign.cell is not None:
                    campaign.cell.stop()
                    campaign.cell = None
            rows.append(row)
            if "error" not in row:
                extra = "; ".join(row["crash_lines"] + row["stall_lines"])
                campaign.say(f"  {case.name}: crashes {row['crashes']}, stalls {row['stalls']} (+{row['stalls_expected']} expected), "
                             f"lost {row['messages_lost']}, drive faults {row['drive_faults']}, recovery {_fmt(row['recovery_s'])} s, "
                             f"refused {row['refused']}, {'passed' if row['passed'] else 'FAILED'} "
                             f"({time.monotonic() - t_start:.0f} s){'; ' + extra if extra else ''}")
    finally:
        recordings = campaign.close()
    load_end = os.getloadavg()
    judged = [r for r in rows if "error" not in r]
    totals = {
        "cases": len(rows), "passed": sum(1 for r in rows if r.get("passed")),
        "crashes": sum(r["crashes"] for r in judged), "stalls": sum(r["stalls"] for r in judged),
        "starved": sum(r.get("starved", 0) for r in judged),
        "messages_lost": sum(r["messages_lost"] for r in judged) + 0,
        "messages_lost_in_files": sum(r["recorder_dropped"] for r in recordings),
        "drive_faults": sum(r["drive_faults"] for r in judged),
        "recovery_s_max": max((r["recovery_s"] for r in judged if r["recovery_s"] is not None), default=None),
        "recordings_ok": all(r["ok"] for r in recordings) and bool(recordings),
    }
    result = {"command": "binpick bench faults " + " ".join(argv), "commit": commit,
              "load_average_start": load_start, "load_average_end": load_end,
              "wall_s": round(time.monotonic() - t_start, 1), "run_root": str(root), "max_recovery_s": args.max_recovery_s,
              "cases": rows, "totals": totals, "recordings": recordings, "stops": campaign.stops}
    print()
    print(table(rows))
    print(f"\n{totals['passed']} of {totals['cases']} cases passed; crashes {totals['crashes']}, stalls {totals['stalls']} (starved {totals['starved']}), "
          f"messages lost {totals['messages_lost']} (files: {totals['messages_lost_in_files']}), drive faults {totals['drive_faults']}, "
          f"slowest recovery {_fmt(totals['recovery_s_max'])} s; recordings "
          f"{'finalised and decoded' if totals['recordings_ok'] else 'NOT all readable'} ({len(recordings)} files); "
          f"load average {load_start[0]:.2f} at the start, {load_end[0]:.2f} at the end")
    for st in campaign.stops:
        print(f"at the end of {st['cell']}: the recorder was {st['recorder_backlog_at_stop']} samples behind, "
              f"{'written' if st['drained'] else 'NOT written'} within {st['drain_s']} s of the sources' stop")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"written to {args.out}; runs in {root}")
    ok = totals["passed"] == totals["cases"] and totals["recordings_ok"] and totals["messages_lost_in_files"] == 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
