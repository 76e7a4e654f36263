"""A running secure cell (lockstep: emulator, controller, vision as separate processes, the router
in its own): strangers cannot move the arm.

A session without a certificate and one with another CA's certificate cannot even connect; the
viewer's identity connects and puts forged robot and gripper commands, a forged drive fault and
a forged wrench, 500 times a second. Every put is refused by the router (and counted there), the
joints stay within one encoder count of an undisturbed run of the same seed at every step, the
gripper does the same, and the cycle events are the undisturbed run's. The cell runs as deployed:
the drives and the controller linked straight to each other over mutual TLS. The emulator is the
only service that listens, on that link's one endpoint, and its session enforces the same rules: the
strangers cannot connect there either, and the viewer's puts made there are refused as well.
``binpick status`` and ``binpick get`` work with the viewer's identity (and get no ground truth)."""
from __future__ import annotations

import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from binpick import codec, keys
from binpick.launch.deployment import parse_deployment
from binpick.launch.launcher import Launcher
from binpick.msgs.v1 import robot_pb2, sensors_pb2
from binpick.security.certs import init_keystore
from binpick.security.session import client_settings, with_direct_link
from binpick.transport import TypedSubscriber, close_session, open_session
from binpick.transport.session import ZenohSettings
from sim.config import EncoderConfig
from tests.conftest import free_port, run_binpick

SCENARIO, SEED, PARTS = "mixed_metal", 3, 3
STEPS = 1500                     # 3 s of sim time: the approach of the first attempt
ENCODER_RAD = 2 * math.pi / EncoderConfig().counts_per_rev
CELL = "cell0"


def cell_spec(endpoint: str, keystore: Path) -> dict:
    lockstep = ["--mode", "lockstep"]
    return {
        "cell": CELL,
        "router": {"endpoint": endpoint},
        "security": {"keystore": str(keystore)},
        "restart_policy": {"max_restarts": 0},
        "services": [
            {"name": "controller", "argv": ["binpick", "controller", *lockstep, "--program", "unknown-objects"], "startup_timeout_s": 60},
            {"name": "vision", "argv": ["binpick", "vision"], "startup_timeout_s": 60},
            {"name": "sim", "argv": ["binpick", "sim", "--scenario", SCENARIO, "--seed", str(SEED), "--parts", str(PARTS), *lockstep],
             "env": {"MUJOCO_GL": "egl"}, "startup_timeout_s": 90},
        ],
    }


class Watch:
    """The evaluator's view of the run: joints, gripper and cycle events by step."""

    def __init__(self, session):
        self.joints: dict[int, list[float]] = {}
        self.gripper: dict[int, tuple[int, float]] = {}
        self.events: list[tuple] = []
        self.refused_by_drives = 0
        self.subs = [
            TypedSubscriber(session, keys.JOINT_STATE.key(CELL), keys.JOINT_STATE,
                            on_message=lambda r: self.joints.setdefault(int(r.msg.header.step), list(r.msg.position_rad))),
            TypedSubscriber(session, keys.GRIPPER_STATE.key(CELL), keys.GRIPPER_STATE,
                            on_message=lambda r: self.gripper.setdefault(int(r.msg.header.step), (r.msg.phase, r.msg.width_m))),
            TypedSubscriber(session, keys.CYCLE_EVENTS.key(CELL), keys.CYCLE_EVENTS,
                            on_message=lambda r: self.events.append((r.msg.header.stamp_ns, r.msg.phase, r.msg.edge, r.msg.detail))),
            TypedSubscriber(session, keys.ROBOT_STATE.key(CELL), keys.ROBOT_STATE, on_message=self._state),
        ]

    def _state(self, r) -> None:
        self.refused_by_drives = max(self.refused_by_drives, int(r.msg.commands_refused))

    @property
    def last_step(self) -> int:
        return max(self.joints, default=-1)

    @property
    def seen_through(self) -> int:
        """The last step both the joints and the gripper have been seen for (the emulator publishes
        them one after the other: the joints of a step may come in before its gripper state)."""
        return min(self.last_step, max(self.gripper, default=-1))

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()


def attack(sessions, watch: Watch, stop: threading.Event, sent: dict) -> None:
    """Forged commands for the step the drives wait on, a forged fault and a forged wrench, every 2 ms,
    from each of ``sessions``."""
    while not stop.is_set():
        step = max(watch.last_step, 0)
        q = watch.joints.get(step, [0.0] * 6)
        cmd = robot_pb2.RobotCommand(position_rad=[v + 0.05 for v in q], velocity_radps=[0.0] * 6, reset_fault=True,
                                     gripper_action=robot_pb2.GripperCommand.CLOSE)
        cmd.header.step = step
        grip = robot_pb2.GripperCommand(action=robot_pb2.GripperCommand.CLOSE)
        grip.header.step = step
        state = robot_pb2.RobotState(fault=robot_pb2.RobotFault(code=robot_pb2.RobotFault.VELOCITY_JUMP, message="forged", step=step))
        state.header.step = step
        wrench = sensors_pb2.Wrench()
        wrench.header.step = step
        wrench.force_n.z = -500.0
        for topic, msg in ((keys.ROBOT_COMMAND, cmd), (keys.GRIPPER_COMMAND, grip), (keys.ROBOT_STATE, state), (keys.JR3_WRENCH, wrench)):
            for session in sessions:
                session.put(topic.key(CELL), codec.encode(msg))
                sent[topic.suffix] = sent.get(topic.suffix, 0) + 1
        time.sleep(0.002)


def listening_sockets(pid: int) -> list[str]:
    """TCP sockets in LISTEN and bound UDP sockets that belong to ``pid``."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table in ("tcp", "tcp6", "udp", "udp6"):
        with open(f"/proc/{pid}/net/{table}") as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                listening = fields[3] == "0A" if table.startswith("tcp") else True
                if fields[9] in inodes and listening:
                    found.append(f"{table} {fields[1]}")
    return found


def run_cell(run_dir: Path, keystore: Path, hostile: bool, secure: bool = True) -> tuple[Watch, dict]:
    endpoint = f"{'tls' if secure else 'tcp'}/127.0.0.1:{free_port()}"
    direct = f"tls/127.0.0.1:{free_port()}"
    spec = cell_spec(endpoint, keystore)
    if secure:
        spec = with_direct_link(spec, direct)
    else:  # the old layout: plain TCP, no identities, no rules
        del spec["security"]
    settings = (lambda name: client_settings(keystore, name, (endpoint,))) if secure else \
        (lambda name: ZenohSettings(connect=(endpoint,)))
    launcher = Launcher(parse_deployment(spec), run_dir=run_dir, out=lambda line: None)
    report: dict = {"sent": {}}
    stop = threading.Event()
    sessions = []
    try:
        launcher.start()
        evaluator = open_session(settings("evaluator"))
        sessions.append(evaluator)
        watch = Watch(evaluator)
        thread = None
        if hostile and not secure:
            viewer = open_session(settings("viewer"))
            sessions.append(viewer)
            thread = threading.Thread(target=attack, args=((viewer,), watch, stop, report["sent"]), daemon=True)
        elif hostile:
            report["listening"] = {name: listening_sockets(pids[-1]) for name, pids in launcher.pids().items() if name != "router"}
            report["direct_port"] = int(direct.rsplit(":", 1)[1])
            report["refused_sessions"] = strangers(endpoint, run_dir / "other_ca")
            report["refused_sessions_direct"] = strangers(direct, run_dir / "other_ca_direct")
            viewer = open_session(client_settings(keystore, "viewer", (endpoint,)))
            # the same viewer, straight on the drives' own session
            viewer_direct = open_session(client_settings(keystore, "viewer", (direct,)))
            sessions += [viewer, viewer_direct]
            thread = threading.Thread(target=attack, args=((viewer, viewer_direct), watch, stop, report["sent"]), daemon=True)
        deadline = time.monotonic() + 300
        while watch.seen_through < STEPS and time.monotonic() < deadline and launcher.failed is None:
            launcher.poll()
            if thread is not None and not thread.is_alive() and watch.last_step >= 0:
                thread.start()
            if hostile and secure and watch.last_step > STEPS // 2 and "status" not in report:
                report["status"] = run_binpick("status", "--connect", endpoint, "--keystore", str(keystore), check=False)
                report["get"] = run_binpick("get", "--connect", endpoint, "--keystore", str(keystore), f"binpick/{CELL}/robot/state", check=False)
                report["get_truth"] = run_binpick("get", "--connect", endpoint, "--keystore", str(keystore),
                                                  f"binpick/{CELL}/sim/truth/parts", check=False)
            time.sleep(0.02)
        assert launcher.failed is None and watch.seen_through >= STEPS, (launcher.failed, watch.last_step, watch.seen_through)
        stop.set()
        if thread is not None and thread.is_alive():
            thread.join(2)
        watch.close()
    finally:
        stop.set()
        for s in sessions:
            close_session(s)
        launcher.stop()
    return watch, report


def run_cells_at_once(tmp_path: Path, keystore: Path, secure: bool) -> list[tuple[Watch, dict]]:
    """The undisturbed run and the attacked one side by side, each a cell of its own (own router,
    ports and run folder; lockstep: the other cell's load changes how long a run takes, not what it
    does): (calm, hostile), each (watch, report)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = [pool.submit(run_cell, tmp_path / name, keystore, hostile=name == "hostile", secure=secure)
                for name in ("calm", "hostile")]
        return [r.result() for r in runs]


def strangers(endpoint: str, other_root: Path) -> list[str]:
    """Sessions that must not connect at all: no certificate (plain TCP, and TLS without a
    client certificate), and a certificate of another CA."""
    other = init_keystore(other_root)
    tries = {
        "plain tcp": ZenohSettings(mode="client", connect=(endpoint.replace("tls/", "tcp/"),), listen=()),
        "tls without a certificate": ZenohSettings(mode="client", connect=(endpoint,), listen=(),
                                                   extra={"transport/link/tls/root_ca_certificate": str(other.ca_cert)}),
        "another CA's controller": client_settings(other.root, "controller", (endpoint,)),
    }
    refused = []
    for name, settings in tries.items():
        try:
            close_session(open_session(settings))
        except Exception:
            refused.append(name)
    return refused


@pytest.mark.slow
def test_strangers_and_the_viewer_cannot_move_the_arm_of_a_running_secure_cell(tmp_path):
    keystore = init_keystore(tmp_path / "keystore").root
    (calm, _), (hostile, report) = run_cells_at_once(tmp_path, keystore, secure=True)

    assert report["refused_sessions"] == ["plain tcp", "tls without a certificate", "another CA's controller"]
    assert all(report["sent"].get(t.suffix, 0) > 100 for t in (keys.ROBOT_COMMAND, keys.GRIPPER_COMMAND, keys.ROBOT_STATE, keys.JR3_WRENCH)), report["sent"]
    assert report["refused_sessions_direct"] == ["plain tcp", "tls without a certificate", "another CA's controller"]
    # the emulator listens on the direct link's endpoint only; no other service listens at all
    port_hex = f"{report['direct_port']:04X}"
    assert [s.rsplit(":", 1)[1] for s in report["listening"]["sim"]] == [port_hex], report["listening"]
    assert all(not found for name, found in report["listening"].items() if name != "sim"), report["listening"]

    steps = range(STEPS + 1)
    worst = max(max(abs(a - b) for a, b in zip(calm.joints[s], hostile.joints[s])) for s in steps)
    assert worst <= ENCODER_RAD, worst
    assert [hostile.gripper[s] for s in steps] == [calm.gripper[s] for s in steps]
    end_ns = STEPS * 2_000_000
    assert [e for e in hostile.events if e[0] <= end_ns] == [e for e in calm.events if e[0] <= end_ns]
    assert len([e for e in calm.events if e[0] <= end_ns]) >= 3
    assert hostile.refused_by_drives == calm.refused_by_drives == 0

    status = report["status"]
    assert status.returncode == 0, status.stderr
    for name in ("router", "sim", "controller", "vision"):
        assert f"\n{name}\n" in f"\n{status.stdout}", status.stdout
    for topic in (keys.ROBOT_COMMAND, keys.GRIPPER_COMMAND, keys.ROBOT_STATE, keys.JR3_WRENCH):
        assert f"refused/viewer/put/ingress/{topic.key(CELL)}:" in status.stdout, status.stdout
    assert report["get"].returncode == 0 and "binpick.v1.RobotState" in report["get"].stdout, report["get"].stdout
    assert report["get_truth"].returncode == 1 and "no reply" in report["get_truth"].stdout


@pytest.mark.long
def test_the_same_attack_moves_the_arm_of_a_cell_without_security(tmp_path):
    """What the test above guards against: the same forged traffic on the old layout (plain TCP,
    no rules) drives the arm off the undisturbed run's path and moves the gripper."""
    keystore = tmp_path / "unused"
    (calm, _), (hostile, report) = run_cells_at_once(tmp_path, keystore, secure=False)
    steps = range(STEPS + 1)
    worst = max(max(abs(a - b) for a, b in zip(calm.joints[s], hostile.joints[s])) for s in steps)
    moved_gripper = sum(hostile.gripper.get(s) != calm.gripper.get(s) for s in steps)
    # which forged command lands first is a race, so only that the arm and the gripper were moved
    assert worst > 100 * ENCODER_RAD and moved_gripper > 0, (worst, moved_gripper, hostile.refused_by_drives, report["sent"])
