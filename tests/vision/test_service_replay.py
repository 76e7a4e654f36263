"""The vision service over Zenoh, fed a recording: depth frames and pose requests of an emulator run
replayed into the running service give the gripper poses recorded with them, bit for bit (timings,
measured with the wall clock, excluded)."""
from __future__ import annotations

import queue
import subprocess
import time
from pathlib import Path

from binpick import codec, keys
from binpick.msgs.v1 import stats_pb2, vision_pb2
from binpick.transport import TypedSubscriber, alive_services, close_session, get, open_session
from services.recorder.replay import replay_file
from services.recorder.samples import iter_samples
from services.vision.recorded import result_differences
from tests.conftest import binpick_cmd

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "vision_replay.mcap"
CELL = "fixture"


def test_replayed_depth_gives_the_recorded_poses(zenoh_router, peer_settings, tmp_path):
    recorded = [s for s in iter_samples(FIXTURE) if s.key.endswith(keys.VISION_RESULT.suffix)]
    assert len(recorded) == 2
    expected = []
    for s in recorded:
        msg = vision_pb2.GripperPoseResult()
        msg.ParseFromString(s.payload)
        assert msg.status == vision_pb2.GripperPoseResult.POSE
        expected.append(msg)

    log = open(tmp_path / "vision.log", "w")
    service = subprocess.Popen(binpick_cmd("vision", "--cell", CELL, "--connect", zenoh_router, "--no-debug-images"),
                               stdout=log, stderr=subprocess.STDOUT)
    session = open_session(peer_settings)
    try:
        deadline = time.monotonic() + 30
        while "vision" not in alive_services(session, CELL, 0.5):
            assert service.poll() is None, (tmp_path / "vision.log").read_text()
            assert time.monotonic() < deadline, "the vision service did not come up"
        results = TypedSubscriber(session, keys.VISION_RESULT.key(CELL), keys.VISION_RESULT)
        replay_file(FIXTURE, session, speed=None,
                    keys=[keys.KINECT_DEPTH.key(CELL), keys.VISION_REQUEST.key(CELL)], wait_for_subscribers_s=10.0)
        got = []
        deadline = time.monotonic() + 30
        while len(got) < len(expected) and time.monotonic() < deadline:
            r = results.get(timeout_s=0.5)
            if r is not None:
                got.append(r.msg)
        assert len(got) == len(expected), (tmp_path / "vision.log").read_text()
        got.sort(key=lambda m: m.request_stamp_ns)
        assert [result_differences(g, w) for g, w in zip(got, expected)] == [[]] * len(expected)
        # the poses answer a get, as every pose key does
        replies = [r for r in session.get(keys.GRIPPER_POSE.key(CELL), timeout=3.0) if r.ok is not None]
        assert len(replies) == 1
        # the camera stream as vision saw it, in sim time: frames 33-34 ms apart (30 Hz), and each
        # request's newest frame taken after the request
        stats = [codec.decode(stats_pb2.ServiceStats, r.ok.payload.to_bytes())
                 for r in get(session, keys.stats_key("vision", CELL), timeout_s=3.0) if r.ok is not None]
        latencies = {l.name: l for l in stats[0].latencies}
        assert 33.0 <= latencies["frame_interval_sim"].p50_ms <= 34.0
        wait = latencies["request_to_newest_frame_sim"]
        assert wait.count == len(expected) and wait.p50_ms > 0.0
    finally:
        close_session(session)
        service.terminate()
        try:
            service.wait(timeout=10)
        except subprocess.TimeoutExpired:
            service.kill()
        log.close()
