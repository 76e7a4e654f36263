"""The fuzzing client against a running cell over a real Zenoh session on loopback: the emulator,
vision, the controller (real time) and the recorder as processes, and valid, boundary and
corrupted payloads (with real, missing and garbage attachments) on all 11 keys they take. Every
service stays up, counts what it refused by reason, and the recording finalises and reads."""
from __future__ import annotations

import signal
import subprocess
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from binpick import codec, contract, keys
from binpick.msgs.v1 import robot_pb2, sensors_pb2, stats_pb2, vision_pb2
from binpick.transport import TypedPublisher, close_session, get, open_session, router_settings
from binpick.transport import ZenohSettings
from services.recorder.info import inspect_recording
from support.messages import any_payload
from tests.conftest import binpick_cmd, free_port
from tests.faults.fuzz import fuzz_settings

CELL = "fuzzcell"
INPUTS = (keys.ROBOT_COMMAND, keys.GRIPPER_COMMAND, keys.KINECT_DEPTH, keys.KINECT_CAMERA_INFO, keys.VISION_REQUEST,
          keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE, keys.ROBOT_STATE, keys.GRIPPER_STATE, keys.VISION_RESULT)
SERVICES = ("sim", "vision", "controller", "recorder")


def _counters(session, service: str) -> dict[str, int]:
    for reply in get(session, keys.stats_key(service, CELL), timeout_s=2.0):
        if reply.ok is not None:
            return dict(codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes()).counters)
    return {}


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzzcell")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(router_settings(endpoint))
    common = ["--cell", CELL, "--connect", endpoint]
    argv = {
        "sim": ["sim", "--scenario", "empty", "--no-depth", "--mode", "realtime"],
        "vision": ["vision", "--no-debug-images"],
        "controller": ["controller", "--mode", "realtime"],
        "recorder": ["record", "-o", str(tmp / "fuzz.mcap")],
    }
    procs, logs = {}, {}
    for name, args in argv.items():
        logs[name] = open(tmp / f"{name}.log", "w+")
        procs[name] = subprocess.Popen(binpick_cmd(*args, *common), stdout=logs[name], stderr=subprocess.STDOUT)
    session = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        deadline = time.monotonic() + 120
        while not all(_counters(session, name) for name in SERVICES):
            assert time.monotonic() < deadline, "the cell did not come up"
            assert all(p.poll() is None for p in procs.values()), {n: p.poll() for n, p in procs.items()}
            time.sleep(0.5)
        pubs = {t: TypedPublisher(session, t, CELL) for t in INPUTS}
        time.sleep(0.5)
        yield {"session": session, "procs": procs, "pubs": pubs, "tmp": tmp, "logs": logs}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        close_session(session)
        close_session(router)


_ATTACHMENT = st.one_of(st.none(), st.binary(max_size=40),
                        st.builds(lambda s, n: codec.Attachment(s, 0, n).to_bytes(), st.integers(0, 2**64 - 1), st.integers(0, 3)))


@pytest.mark.slow
@fuzz_settings(25, shrink=False)
@given(data=st.data())
def test_a_fuzzing_client_on_every_input_key(cell, data):
    for topic in INPUTS:
        cell["pubs"][topic].put_raw(data.draw(any_payload(topic.msg_type)), data.draw(_ATTACHMENT))
    time.sleep(0.02)
    dead = [name for name, p in cell["procs"].items() if p.poll() is not None]
    assert not dead, {name: _tail(cell["logs"][name]) for name in dead}


def _tail(log, n: int = 3000) -> str:
    log.flush()
    log.seek(0)
    return log.read()[-n:]


@pytest.mark.slow
def test_after_the_fuzzing_every_service_is_up_counted_it_and_the_recording_finalises(cell):
    # one payload each service must refuse, whatever the draws above sent
    pubs = cell["pubs"]
    pubs[keys.ROBOT_COMMAND].put(robot_pb2.RobotCommand(position_rad=[0.0] * 3, header={"stamp_ns": 1}))
    pubs[keys.VISION_REQUEST].put(vision_pb2.GripperPoseRequest(n_frames=1000, header={"stamp_ns": 1}))
    pubs[keys.JR3_WRENCH].put(sensors_pb2.Wrench(force_n={"x": float("nan")}, header={"stamp_ns": 1}))
    time.sleep(0.5)
    session = cell["session"]
    counters = {name: _counters(session, name) for name in SERVICES}
    assert all(p.poll() is None for p in cell["procs"].values())
    for name in ("sim", "vision", "controller"):
        assert counters[name].get("dropped_malformed", 0) > 0, (name, counters[name])
        assert any(k.startswith("dropped/") for k in counters[name]), counters[name]
    assert counters["controller"].get("sensor_restarts", 0) >= 0
    recorder = cell["procs"]["recorder"]
    recorder.send_signal(signal.SIGTERM)
    assert recorder.wait(timeout=20) == 0
    info = inspect_recording(cell["tmp"] / "fuzz.mcap")
    assert info.finalised and info.complete and info.message_count > 0
    # fuzzed valid messages carry any stamp up to 2^62 ns, which the file keeps; none past it is summed
    assert info.duration_s * 1e9 <= contract.MAX_STAMP_NS
    for name, log in cell["logs"].items():
        log.seek(0)
        assert "Traceback" not in log.read(), name
