"""Property-based fuzzing of every message type against each service's decode-and-handle path, in
process: valid, boundary and corrupted payloads (tests/support/messages.py), with the sequence
numbers a sender, a duplicate or a reordering gives them. Nothing but a counted rejection may come
of a bad payload; a good one is handled. Fixed seed in CI; ``BINPICK_FUZZ_EXAMPLES=N`` runs longer."""
from __future__ import annotations

import types

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader

from binpick import codec, keys
from binpick.errors import MalformedMessage
from binpick.service.stats import Stats
from binpick.transport import DropCounter
from binpick.transport.pubsub import StreamGuard, decode_sample
from support.messages import TYPES, FakeSample, any_payload, broken
from tests.faults.fuzz import fuzz_settings

CELL = "fuzzcell"


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.DESCRIPTOR.full_name)
@fuzz_settings(20)
@given(data=st.data())
def test_decode_gives_a_message_within_its_contract_or_a_reason(msg_type, data):
    payload = data.draw(any_payload(msg_type))
    try:
        msg = codec.decode(msg_type, payload)
    except MalformedMessage as exc:
        assert exc.reason != "malformed" and exc.reason.isidentifier()
        return
    assert codec.decode(msg_type, codec.encode(msg)) == msg


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.DESCRIPTOR.full_name)
@fuzz_settings(10)
@given(data=st.data())
def test_a_broken_contract_is_always_refused(msg_type, data):
    payload = data.draw(broken(msg_type))
    if payload is None:
        return  # the type has no clause these strategies break (it is checked for stamps only)
    with pytest.raises(MalformedMessage):
        codec.decode(msg_type, payload)


def _attachments(n: int):
    """Sequence numbers of one sender, with a duplicate, a reordering or a second sender among them."""
    return st.lists(st.tuples(st.integers(0, 3), st.integers(0, n + 2)), min_size=n, max_size=n)


def _deliver(topic: keys.Topic, payloads: list[bytes], seqs, drops: DropCounter, guard: StreamGuard):
    out = []
    for payload, (sender, seq) in zip(payloads, seqs):
        att = codec.Attachment(seq, 0, sender).to_bytes()
        received = decode_sample(FakeSample(topic.key(CELL), payload, att), topic, drops, guard)
        if received is not None:
            out.append(received)
    return out


@pytest.fixture(scope="module")
def emulator():
    from sim.config import DriveLimits, EmulatorConfig
    from sim.scenarios import build

    emu = build("empty", 0, EmulatorConfig(depth=False, drive=DriveLimits(max_command_age_steps=25, extrapolate_missing_steps=25)),
                depth="off")
    yield emu
    emu.close()


@fuzz_settings(30)
@given(data=st.data())
def test_emulator_commands(emulator, data):
    from sim.commands import Command
    from sim.service import Inbox

    inbox, drops, guard = Inbox(), DropCounter(), StreamGuard()
    n = data.draw(st.integers(1, 6))
    for topic in (keys.ROBOT_COMMAND, keys.GRIPPER_COMMAND):
        payloads = [data.draw(any_payload(topic.msg_type)) for _ in range(n)]
        handler = inbox.on_robot_command if topic is keys.ROBOT_COMMAND else inbox.on_gripper_command
        for received in _deliver(topic, payloads, data.draw(_attachments(n)), drops, guard):
            if topic is keys.ROBOT_COMMAND and data.draw(st.booleans()):
                received.msg.header.step = emulator.step_index  # answers the current step: the drives judge it
            handler(received)
    o = emulator.step(Command(inbox.take_latest(), inbox.take_gripper(None)))
    assert np.all(np.isfinite(o.robot.position_rad)) and np.all(np.isfinite(o.robot.setpoint_rad))


@pytest.fixture(scope="module")
def vision_service():
    from binpick.cell.cell import load_cell
    from binpick.cell.gripper import load_gripper
    from services.vision.engine import VisionEngine
    from services.vision.service import VisionService

    cell = load_cell()
    replies = []
    frame = types.SimpleNamespace(stats=Stats("vision"), drops=DropCounter(), last_stamp_ns=0)
    service = VisionService(VisionEngine(cell, load_gripper("parallel_jaw")), frame, (cell.camera.height, cell.camera.width),
                            lambda reply, cpu_ms: replies.append(reply))
    service.replies = replies
    return service


@st.composite
def camera_frame(draw, shape_px):
    """A depth frame of the camera's size: a plane at a drawn depth, holes and a block on it."""
    from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

    h, w = shape_px
    depth = np.full((h, w), draw(st.integers(0, 2000)), dtype="<u2")
    r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
    depth[r:r + 60, c:c + 40] = draw(st.integers(0, 65535))
    img = RawImage(width=w, height=h, step=2 * w, encoding="16UC1", frame_id="kinect", data=depth.tobytes())
    codec.set_stamp_ns(img, draw(st.integers(0, 10**10)))
    return codec.encode(img)


@fuzz_settings(20)
@given(data=st.data())
def test_vision_depth_frames_and_requests(vision_service, data):
    drops, guard = DropCounter(), StreamGuard()
    shape = vision_service.shape_px
    n = data.draw(st.integers(1, 4))
    depth = [data.draw(st.one_of(any_payload(keys.KINECT_DEPTH.msg_type), camera_frame(shape))) for _ in range(n)]
    requests = [data.draw(any_payload(keys.VISION_REQUEST.msg_type)) for _ in range(n)]
    vision_service.frame.drops = drops
    for received in _deliver(keys.KINECT_DEPTH, depth, data.draw(_attachments(n)), drops, guard):
        vision_service.handle(received)
    for received in _deliver(keys.VISION_REQUEST, requests, data.draw(_attachments(n)), drops, guard):
        vision_service.handle(received)
    assert all(f.depth_mm.shape == shape for f in vision_service.engine.frames)
    assert len(vision_service.engine.pending) <= 64 or pytest.fail("requests pile up")
    vision_service.engine.pending = vision_service.engine.pending[-8:]  # bounded across examples


@pytest.fixture(scope="module")
def controller():
    from binpick.cell.cell import load_cell
    from services.estimation.arm import ArmModel
    from services.estimation.config import ControllerConfig
    from services.estimation.controller import Controller
    from services.estimation.programs.unknown_objects import unknown_objects

    return Controller(ArmModel(load_cell()), ControllerConfig.load(None, []), unknown_objects, lockstep=False)


@st.composite
def sensor_step(draw, emu_output):
    """One step's four samples as the emulator sends them, each maybe replaced by a fuzzed payload."""
    from sim import messages

    step = draw(st.integers(0, 5000))
    msgs = {keys.JR3_WRENCH: messages.wrench_msg(emu_output), keys.ADIS_IMU: messages.imu_msg(emu_output),
            keys.JOINT_STATE: messages.joint_state_msg(emu_output), keys.ROBOT_STATE: messages.robot_state_msg(emu_output),
            keys.GRIPPER_STATE: messages.gripper_state_msg(emu_output)}
    out = []
    for topic, msg in msgs.items():
        msg.header.step, msg.header.stamp_ns = step, 2_000_000 * step
        fuzzed = draw(st.booleans())
        out.append((topic, draw(any_payload(topic.msg_type)) if fuzzed else codec.encode(msg)))
    return out


@fuzz_settings(20)
@given(data=st.data())
def test_controller_sensor_streams_and_vision_results(controller, emulator, data):
    from services.estimation.frame_assembler import FrameAssembler
    from services.estimation.service import out_of_reach, vision_pose_from_msg

    assembler, drops, guards = FrameAssembler(), DropCounter(), {}
    for _ in range(data.draw(st.integers(1, 4))):
        for topic, payload in data.draw(sensor_step(emulator.last_output)):
            seq = data.draw(st.integers(0, 10))
            received = decode_sample(FakeSample(topic.key(CELL), payload, codec.Attachment(seq, 0, 1).to_bytes()), topic, drops,
                                     guards.setdefault(topic, StreamGuard()))
            if received is None or out_of_reach(received.msg, controller.limits.lower_rad, controller.limits.upper_rad):
                continue
            if topic is keys.ROBOT_STATE:
                if received.msg.fault.code:
                    controller.on_drive_fault(int(received.msg.fault.step), received.msg.fault.message,
                                              np.array(received.msg.commanded_position_rad))
                continue
            restarts = assembler.restarts
            frame = assembler.add(received.msg, received.new_stream)
            if assembler.restarts != restarts:
                controller.on_sensor_restart(None)
            if frame is not None:
                out = controller.on_frame(frame)
                assert np.all(np.isfinite(out.position_rad))
    result = data.draw(any_payload(keys.VISION_RESULT.msg_type))
    try:
        msg = codec.decode(keys.VISION_RESULT.msg_type, result)
    except MalformedMessage:
        return
    if controller.frame is not None:
        controller.deliver_vision(vision_pose_from_msg(msg))


@fuzz_settings(20)
@given(data=st.data())
def test_recorder_takes_anything_and_its_file_reads(tmp_path_factory, data):
    from services.recorder.mcap_writer import McapWriter
    from services.recorder.sink import SampleSink

    path = tmp_path_factory.mktemp("fuzz") / "r.mcap"
    sink = SampleSink(McapWriter(path))
    topics = list(keys.TOPICS)
    n = data.draw(st.integers(1, 12))
    for i in range(n):
        topic = data.draw(st.sampled_from(topics))
        key = topic.key(CELL) if data.draw(st.integers(0, 9)) else f"binpick/{CELL}/not/a/topic"
        attachment = data.draw(st.one_of(st.none(), st.binary(max_size=30),
                                         st.builds(lambda s: codec.Attachment(s, 1, 2).to_bytes(), st.integers(0, 2**64 - 1))))
        sink.add(key, data.draw(any_payload(topic.msg_type)), attachment, data.draw(st.integers(0, 2**64 - 1)))
    sink.finish()
    with open(path, "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == sum(sink.recorded.values())
