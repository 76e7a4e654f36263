"""The crashes and the silent stall a fuzzing client and signals found in a running cell (issue 19's
table), each as a test: a 3-position robot/command, a depth frame whose step is not 2 x width,
random bytes on a Foxglove-typed key at the recorder, a restarted emulator the controller never
answered again, and a command stamped 2^64 - 1 that made ``binpick info`` report 584 years."""
from __future__ import annotations

import json
import subprocess
import time

import numpy as np
import pytest
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from binpick import codec, keys
from binpick.msgs.v1 import robot_pb2, stats_pb2
from binpick.transport import DropCounter, TypedPublisher, TypedSubscriber, close_session, get, open_session
from binpick.transport.pubsub import decode_sample
from services.recorder.info import inspect_recording
from services.recorder.mcap_reader import McapReader
from services.recorder.mcap_writer import McapWriter
from services.recorder.sink import SampleSink
from sim import messages
from sim.commands import Command
from sim.config import DriveLimits, EmulatorConfig
from sim.scenarios import build
from support.messages import FakeSample
from support.probes import wait_until
from tests.conftest import binpick_cmd

CELL = "faultcell"


def _realtime_emulator():
    return build("empty", 0, EmulatorConfig(depth=False, drive=DriveLimits(max_command_age_steps=25, extrapolate_missing_steps=25)),
                 depth="off")


def _counters(session, service: str) -> dict[str, int]:
    for reply in get(session, keys.stats_key(service, CELL), timeout_s=2.0):
        if reply.ok is not None:
            return dict(codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes()).counters)
    return {}


def test_a_three_position_robot_command_is_refused_at_the_edge_and_the_emulator_steps_on():
    """Was: sim/emulator.py _accept_realtime, operands could not be broadcast together with shapes (3,) (6,)."""
    from sim.service import Inbox

    emu = _realtime_emulator()
    try:
        inbox, drops = Inbox(), DropCounter()
        cmd = robot_pb2.RobotCommand(position_rad=[0.1, 0.2, 0.3], velocity_radps=[0.0] * 6)
        cmd.header.step = emu.step_index
        received = decode_sample(FakeSample(keys.ROBOT_COMMAND.key(CELL), codec.encode(cmd)), keys.ROBOT_COMMAND, drops)
        if received is not None:
            inbox.on_robot_command(received)
        for _ in range(3):
            o = emu.step(Command(inbox.take_latest(), inbox.take_gripper(None)))
        assert received is None and drops.by_reason == {"length": 1}
        assert o.robot.fault.code == 0 and o.step == 3
    finally:
        emu.close()


def _depth_1281(stamp_s: int = 1) -> RawImage:
    # 240 rows of 1281 bytes: the codec's step x height check holds, yet no row holds whole 16-bit pixels
    img = RawImage(width=640, height=240, step=1281, encoding="16UC1", frame_id="kinect", data=bytes(1281 * 240))
    img.timestamp.seconds = stamp_s
    return img


def test_a_depth_frame_whose_step_is_not_whole_pixels_does_not_reach_vision(zenoh_router, peer_session):
    """Was: services/vision/service.py, cannot reshape array of size 307440 into shape (480,640)."""
    proc = subprocess.Popen(binpick_cmd("vision", "--cell", CELL, "--connect", zenoh_router, "--no-debug-images"),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_until(lambda: _counters(peer_session, "vision") != {} or proc.poll() is not None, 60.0)
        pub = TypedPublisher(peer_session, keys.KINECT_DEPTH, CELL)
        time.sleep(0.5)  # the subscription reaches the router
        pub.put(_depth_1281())
        odd = RawImage(width=320, height=240, step=640, encoding="16UC1", frame_id="kinect", data=bytes(640 * 240))
        odd.timestamp.seconds = 2
        pub.put(odd)  # whole pixels, but not the camera's size
        assert wait_until(lambda: _counters(peer_session, "vision").get("dropped/image_shape", 0) == 1, 10.0)
        counters = _counters(peer_session, "vision")
        assert proc.poll() is None
        assert counters["dropped/image_step"] == 1 and counters.get("frames", 0) == 0
    finally:
        proc.terminate()
        out = proc.communicate(timeout=30)[0]
    assert "Traceback" not in out, out


def test_random_bytes_on_a_foxglove_key_are_recorded_and_the_file_finalises(tmp_path):
    """Was: mcap/records.py write8(publish_time), struct.error: argument out of range; the recorder restarted."""
    pose = PoseInFrame(frame_id="world")
    pose.timestamp.seconds = 2**62  # what random bytes parse into: 4.6e27 ns, no 64-bit stamp
    good = PoseInFrame(frame_id="world")
    good.timestamp.seconds = 3
    sink = SampleSink(McapWriter(tmp_path / "r.mcap"))
    key = keys.GRIPPER_POSE.key(CELL)
    assert sink.add(key, codec.encode(good), codec.Attachment(0, 1).to_bytes(), 10)
    assert sink.add(key, codec.encode(pose), codec.Attachment(1, 1).to_bytes(), 11)
    assert sink.add(key, bytes(range(7, 250, 3)), codec.Attachment(2, 1).to_bytes(), 12)
    sink.finish()
    reader = McapReader(tmp_path / "r.mcap")
    raws = list(reader.messages())
    assert reader.finalised and len(raws) == 3
    assert [r.publish_time_ns for r in raws] == [3_000_000_000] * 3  # the key's last sensible stamp
    assert sink.malformed[key] == 2


def _program_counters(session, service: str) -> dict[str, float]:
    """The controller program's own counters (catch-up cycles, recoveries, ...), its stats key's values."""
    for reply in get(session, keys.stats_key(service, CELL), timeout_s=2.0):
        if reply.ok is not None:
            return dict(codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes()).values)
    return {}


def _emulator_streams(session):
    return {t: TypedPublisher(session, t, CELL) for t in (keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE, keys.ROBOT_STATE,
                                                            keys.GRIPPER_STATE)}


def _run_steps(pubs, emu, n: int) -> None:
    """Publish ``n`` steps of an arm at rest, paced at 2 ms, in the emulator's order (gripper state last)."""
    t0 = time.monotonic()
    for i in range(n):
        o = emu.step(None)
        pubs[keys.JR3_WRENCH].put(messages.wrench_msg(o))
        pubs[keys.ADIS_IMU].put(messages.imu_msg(o))
        pubs[keys.JOINT_STATE].put(messages.joint_state_msg(o))
        pubs[keys.ROBOT_STATE].put(messages.robot_state_msg(o))
        pubs[keys.GRIPPER_STATE].put(messages.gripper_state_msg(o))
        time.sleep(max(0.0, t0 + 0.002 * (i + 1) - time.monotonic()))


def test_the_controller_answers_a_restarted_emulator(zenoh_router, peer_session, peer_settings):
    """Was: SIGKILL of the emulator, restarted at once, and the controller sent no command again (its
    frame assembler kept the old last step and dropped every sample of the new emulator, from step 0)."""
    commands = TypedSubscriber(peer_session, keys.ROBOT_COMMAND.key(CELL), keys.ROBOT_COMMAND)
    proc = subprocess.Popen(binpick_cmd("controller", "--mode", "realtime", "--cell", CELL, "--connect", zenoh_router),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    first = open_session(peer_settings)
    try:
        assert wait_until(lambda: _counters(peer_session, "controller") != {} or proc.poll() is not None, 60.0)
        emu = _realtime_emulator()
        pubs = _emulator_streams(first)
        time.sleep(0.5)
        _run_steps(pubs, emu, 600)  # the first emulator runs to step 600
        assert wait_until(lambda: commands.queue.qsize() > 100, 5.0), "the controller never answered the first emulator"
        close_session(first)  # killed: its session goes, a new one comes with steps from 0
        emu.close()
        # on a loaded machine the controller may still be answering the first emulator's backlog
        deadline = time.monotonic() + 20.0
        while commands.drain() and time.monotonic() < deadline:
            time.sleep(0.5)
        second = open_session(peer_settings)
        try:
            emu = _realtime_emulator()
            pubs = _emulator_streams(second)
            time.sleep(0.5)
            _run_steps(pubs, emu, 300)
            time.sleep(0.3)
            answered = [r.msg.header.step for r in commands.drain()]
            emu.close()
            counters = _counters(peer_session, "controller")
        finally:
            close_session(second)
        assert proc.poll() is None
        assert len(answered) > 100 and max(answered) <= 300, answered[-5:]
        assert counters["sensor_restarts"] >= 1
    finally:
        proc.terminate()
        out = proc.communicate(timeout=30)[0]
    assert "sensor streams started over" in out


def test_info_flags_a_stamp_of_2_64_minus_1_and_leaves_it_out_of_the_duration(tmp_path, capsys):
    """Was: ``binpick info`` reported a run of 18446744073.710 s."""
    from services.recorder.info import main as info_main

    writer = McapWriter(tmp_path / "r.mcap")
    from services.recorder import channels
    from services.recorder.schema import PROTOBUF, protobuf_schema

    ch = writer.add_channel(keys.ROBOT_COMMAND.key(CELL), PROTOBUF, protobuf_schema(robot_pb2.RobotCommand),
                            channels.channel_metadata(True, False))
    for i in range(100):
        stamp = 2**64 - 1 if i == 50 else 2_000_000 * i
        writer.write(ch, b"", 1_000 + i, stamp, i if i < 60 else i + 5)  # 5 messages lost after seq 59
    writer.finish()
    info = inspect_recording(tmp_path / "r.mcap")
    assert info.duration_s == pytest.approx(0.198)
    assert info.stamps_flagged == 1 and info.messages_missing == 5
    assert info.keys[0].rate_hz == pytest.approx(98 / 0.198)  # 99 sensible stamps over 0.198 s
    assert info_main([str(tmp_path / "r.mcap")]) == 0
    out = capsys.readouterr().out
    assert "duration: 0.198 s" in out and "1 messages carry stamps that make no sense" in out
    assert "5 messages missing in 1 sequence gaps" in out
    as_json = inspect_recording(tmp_path / "r.mcap").to_dict()
    assert json.loads(json.dumps(as_json))["stamps_flagged"] == 1


class _GatedSink(SampleSink):
    """A sink whose writes wait for a gate: a writer thread that fell behind."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        import threading

        self.gate = threading.Event()

    def add(self, *args):
        self.gate.wait()
        return super().add(*args)


@pytest.mark.parametrize("spool_bytes", [4 * 1024**2, 0], ids=["spool", "no-spool"])
def test_a_recorder_behind_holds_a_bounded_backlog_spools_the_rest_and_writes_what_it_dropped(tmp_path, peer_session, peer_settings,
                                                                                             spool_bytes):
    """Was: a flood of vision/request grew the recorder's queue to 137,454 messages (lost on a kill).
    Memory holds 20 kB here: with a spool nothing is lost; without one the rest is dropped and counted."""
    from services.recorder.record import Recorder

    sink = _GatedSink(McapWriter(tmp_path / "r.mcap"))
    recorder = Recorder(peer_session, [keys.all_keys(CELL)], sink, flush_interval_s=0.1, max_backlog_bytes=20_000,
                        max_spool_bytes=spool_bytes)
    sender = open_session(peer_settings)
    try:
        pub = TypedPublisher(sender, keys.KINECT_DEPTH, CELL)
        time.sleep(0.5)
        for i in range(60):
            img = RawImage(width=500, height=1, step=1000, encoding="16UC1", frame_id="kinect", data=bytes(1000))
            codec.set_stamp_ns(img, 1_000_000 * (i + 1))
            pub.put(img)
        assert wait_until(lambda: sum(recorder.dropped.values()) + recorder.backlog >= 59, 10.0)
        assert recorder.backlog_bytes <= 20_000
    finally:
        close_session(sender)
    sink.gate.set()
    recorder.close()
    info = inspect_recording(tmp_path / "r.mcap")
    kept = sum(k.count for k in info.keys)
    assert kept + info.recorder_dropped == 60 and info.recorder_dropped == recorder.dropped_total
    if spool_bytes:
        assert kept == 60 and recorder.spooled >= 39 and info.messages_missing == 0
        assert [r.publish_time_ns for r in McapReader(tmp_path / "r.mcap").messages()] == [1_000_000 * (i + 1) for i in range(60)]
    else:
        assert 0 < kept <= 21


class _SlowSink(SampleSink):
    """A sink that takes 20 ms a sample: a loaded machine."""

    def add(self, *args):
        time.sleep(0.02)
        return super().add(*args)


def test_a_stop_under_load_writes_what_it_can_in_its_drain_time_and_counts_the_rest(tmp_path, peer_session, peer_settings):
    """Was: a loaded demo's recorder was SIGKILLed after the grace period, its file unreadable."""
    from services.recorder.record import Recorder

    sink = _SlowSink(McapWriter(tmp_path / "r.mcap"))
    recorder = Recorder(peer_session, [keys.all_keys(CELL)], sink, flush_interval_s=0.1, max_backlog_bytes=2_000)  # spooled
    sender = open_session(peer_settings)
    try:
        pub = TypedPublisher(sender, keys.GRIPPER_POSE, CELL)
        time.sleep(0.5)
        for i in range(200):
            pose = PoseInFrame(frame_id="world")
            codec.set_stamp_ns(pose, 1_000_000 * (i + 1))
            pub.put(pose)
        assert wait_until(lambda: recorder.backlog + sum(sink.recorded.values()) >= 199, 10.0)
    finally:
        close_session(sender)
    recorder.close(drain_s=0.3)  # about 15 of the queued samples get written
    info = inspect_recording(tmp_path / "r.mcap")
    kept = sum(k.count for k in info.keys)
    assert info.finalised and 0 < kept < 150
    assert kept + info.recorder_dropped == 200


def _vision_service():
    import types

    from binpick.cell.cell import load_cell
    from binpick.cell.gripper import load_gripper
    from binpick.service.stats import Stats
    from services.vision.engine import VisionEngine
    from services.vision.service import VisionService

    cell = load_cell()
    replies = []
    frame = types.SimpleNamespace(stats=Stats("vision"), drops=DropCounter(), last_stamp_ns=0)
    service = VisionService(VisionEngine(cell, load_gripper("parallel_jaw")), frame, (cell.camera.height, cell.camera.width),
                            lambda reply, cpu_ms: replies.append(reply))
    return service, replies


def _received(topic: keys.Topic, msg, sender: int | None, seq: int):
    att = None if sender is None else codec.Attachment(seq, 0, sender).to_bytes()
    return decode_sample(FakeSample(topic.key(CELL), codec.encode(msg), att), topic, DropCounter())


@pytest.mark.parametrize("flood_sender", [None, 7], ids=["no-sender-id", "one-sender"])
def test_a_flood_of_pose_requests_costs_vision_a_few_poses_and_the_controller_is_answered(flood_sender):
    """Was: a flood of vision/request (2.85k/s); vision computed every request in turn, the
    controller's request waited behind thousands of them."""
    from services.vision.engine import MAX_ANONYMOUS_PENDING
    from binpick.msgs.v1 import vision_pb2

    service, replies = _vision_service()
    h, w = service.shape_px
    frames = []
    for i in range(3):
        img = RawImage(width=w, height=h, step=2 * w, encoding="16UC1", frame_id="kinect",
                       data=np.full((h, w), 1200, dtype="<u2").tobytes())
        codec.set_stamp_ns(img, 1_000_000_000 + 33_333_334 * i)
        frames.append(_received(keys.KINECT_DEPTH, img, 1, i))
    service.handle_all(frames)

    def request(stamp_ns: int, sender, seq: int):
        req = vision_pb2.GripperPoseRequest(n_frames=1, grasp_type=vision_pb2.OUTER)
        req.header.stamp_ns = stamp_ns
        return _received(keys.VISION_REQUEST, req, sender, seq)

    flood = [request(1_100_000_000 + i, flood_sender, i) for i in range(500)]
    controller = request(1_050_000_000, 42, 0)
    service.handle_all(flood[:250] + [controller] + flood[250:])  # what queued while vision computed
    answered = [r.request.stamp_ns for r in replies]
    assert answered[0] == 1_050_000_000  # the controller's first: it has a sender id
    assert len(replies) <= 1 + (1 if flood_sender else MAX_ANONYMOUS_PENDING)
    assert service.stats.counters["requests"] == 501 and service.engine.pending == []


def test_a_stopped_controller_resumes_from_the_drives_hold_without_a_fault(zenoh_router, peer_session, peer_settings):
    """The controller process stopped for 0.2 s (SIGSTOP: what a virtual machine's host does to a
    vCPU for 100 ms at a time when both are busy) with the arm at rest, waiting for vision: the
    drives extrapolate its last command for 25 steps, then hold and say so in robot/state; back,
    the controller answers from their setpoint (counted as resumed_from_drive_hold) and the drives
    take its commands again without a fault. (Stops in motion: tests/controller/test_resume_after_hold.py.)"""
    import os
    import signal

    from sim.messages import joint_command
    commands = TypedSubscriber(peer_session, keys.ROBOT_COMMAND.key(CELL), keys.ROBOT_COMMAND)
    proc = subprocess.Popen(binpick_cmd("controller", "--mode", "realtime", "--cell", CELL, "--connect", zenoh_router),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    session = open_session(peer_settings)
    emu = _realtime_emulator()
    try:
        assert wait_until(lambda: _counters(peer_session, "controller") != {} or proc.poll() is not None, 60.0)
        pubs = _emulator_streams(session)
        time.sleep(0.5)
        holding = 0
        t0 = time.monotonic()
        for i in range(3000):  # 6 s: the stop at 4 s, the arm out of the camera's view by then
            latest = None
            for r in commands.drain():
                latest = r.msg
            if i == 2000:
                assert np.abs(emu.qd_sp).max() == 0.0, "the arm still moves: the program's first move took longer"
                os.kill(proc.pid, signal.SIGSTOP)
            if i == 2100:
                os.kill(proc.pid, signal.SIGCONT)
            o = emu.step(Command(joint_command(latest)) if latest is not None else None)
            holding += o.robot.holding and i > 100
            for topic, make in ((keys.JR3_WRENCH, messages.wrench_msg), (keys.ADIS_IMU, messages.imu_msg),
                                (keys.JOINT_STATE, messages.joint_state_msg), (keys.ROBOT_STATE, messages.robot_state_msg),
                                (keys.GRIPPER_STATE, messages.gripper_state_msg)):
                pubs[topic].put(make(o))
            time.sleep(max(0.0, t0 + 0.002 * (i + 1) - time.monotonic()))
        time.sleep(0.6)  # the counters go out twice a second
        program = _program_counters(peer_session, "controller")
        assert holding > 0, "the drives never held: the stop was not long enough to test anything"
        assert emu.n_faults == 0, emu.fault.message
        assert program.get("resumed_from_drive_hold", 0) >= 1, program
        assert program.get("drive_fault_recoveries", 0) == 0
    finally:
        os.kill(proc.pid, signal.SIGCONT)
        emu.close()
        close_session(session)
        proc.terminate()
        proc.communicate(timeout=30)
