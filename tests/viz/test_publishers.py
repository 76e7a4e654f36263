"""What the controller and vision send for the view, and when: tf once per 20 ms of sim time, the
scene at the start and when the measured jaw gap moves, points at most every 200 ms."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.service.stats import Stats
from binpick.viz import frames
from services.estimation.arm import ArmModel
from services.estimation.cell_view import CellViewPublisher
from services.estimation.sensor_frame import SensorFrame
from services.vision.cell_view import VisionViewPublisher
from services.vision.engine import DepthSample

CELL = load_cell()


class _Publisher:
    def __init__(self, topic, sent):
        self.topic, self.sent = topic, sent

    def put(self, msg) -> None:  # encoded at once, as TypedPublisher does (the tf message is reused)
        self.sent.append((self.topic.suffix, type(msg).FromString(msg.SerializeToString())))


class _Frame:
    """What the publishers use of a ServiceFrame: publishers and stats."""

    def __init__(self):
        self.sent: list = []
        self.stats = Stats("test")

    def publisher(self, topic):
        return _Publisher(topic, self.sent)


def _sensor_frame(step: int, gap_m: float) -> SensorFrame:
    z = np.zeros(3)
    return SensorFrame(step=step, stamp_ns=2_000_000 * step, q_rad=np.array(CELL_ARM.params.q_home_rad), qd_rad_s=np.zeros(6),
                       force_S_n=z, torque_S_nm=z, a_S_jr3_mps2=z, alpha_S_jr3_radps2=z, w_I_radps=z, a_I_mps2=z,
                       gripper_width_m=gap_m, gripper_closed=False, gripper_open=True)


CELL_ARM = ArmModel(CELL)


def test_tf_at_50_hz_and_the_scene_when_the_jaws_move():
    frame = _Frame()
    view = CellViewPublisher(frame, CELL_ARM)
    X_GO = np.eye(4)
    for step in range(500):  # 1 s; the jaws close from 80 to 20 mm between 0.4 and 0.5 s
        gap = float(np.interp(step, [200, 250], [0.08, 0.02]))
        view.on_cycle(_sensor_frame(step, gap), X_GO if step >= 300 else None)
    tf = [m for k, m in frame.sent if k == keys.TRANSFORMS.suffix]
    scenes = [m for k, m in frame.sent if k == keys.SCENE.suffix]
    assert len(tf) == 50
    assert [t.transforms[0].timestamp.nanos for t in tf[:3]] == [0, 20_000_000, 40_000_000]
    assert not any(t.child_frame_id == frames.PART for t in tf[10].transforms)
    assert tf[-1].transforms[-1].child_frame_id == frames.PART  # the held part once there is an estimate
    gaps = [float(next(m.value for e in s.entities if e.id == "gripper/jaws" for m in e.metadata if m.key == "gap_mm")) for s in scenes]
    assert gaps[0] == 80.0 and gaps[-1] == 20.0  # the first scene and the jaws where they stopped
    assert 2 <= len(scenes) <= 4  # not every step of the motion: at most every 200 ms


def test_points_at_most_every_200_ms():
    frame = _Frame()
    view = VisionViewPublisher(frame, CELL, CELL.gripper.geometry)
    depth = np.full(CELL.camera.shape, 1000, np.uint16)
    for i in range(30):  # 1 s of frames at 30 Hz
        view.on_frame(DepthSample(i, i * 33_333_333, depth))
    stamps = [m.timestamp.seconds * 10**9 + m.timestamp.nanos for _, m in frame.sent]
    assert len(stamps) == 5 and min(np.diff(stamps)) >= 200_000_000
    assert all(len(m.data) // m.point_stride == (480 // 4) * (640 // 4) for _, m in frame.sent)
