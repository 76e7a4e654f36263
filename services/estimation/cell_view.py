"""The controller's view of the cell for people: the frame tree at 50 Hz sim time on ``tf`` and the
scene (cell, arm, jaws at the measured gap) on ``scene`` when it changes, both built from what the
controller already holds (the step's encoders and gripper width, the arm model with its deflection,
config/cell.json, the held part's estimate). Published after the step's command is out, so it never
delays the drives; its cost is its own stats entry (``view_publish``)."""
from __future__ import annotations

import numpy as np

from binpick import keys
from binpick.service import ServiceFrame
from binpick.viz.frames import FrameEdge, GRIPPER, PART, link_edges, static_edges
from binpick.viz.messages import FrameTransformsWriter
from binpick.viz.scene import SceneWriter
from services.estimation.arm import ArmModel
from services.estimation.sensor_frame import SensorFrame

TF_PERIOD_NS = 20_000_000        # 50 Hz sim time
SCENE_MIN_PERIOD_NS = 200_000_000  # the jaws redrawn at most 5 times a second while they move
JAW_GAP_CHANGE_M = 0.002


class CellViewPublisher:
    def __init__(self, frame: ServiceFrame, arm: ArmModel):
        self.arm = arm
        self.pub_tf = frame.publisher(keys.TRANSFORMS)
        self.pub_scene = frame.publisher(keys.SCENE)
        self.cost = frame.stats.latency("view_publish")
        self._static = static_edges(arm.cell)
        self._tf = FrameTransformsWriter(arm.cell, arm.params)
        self._scene = SceneWriter(arm.cell, arm.params)
        self._tf_slot = -1
        self._scene_gap_m: float | None = None
        self._scene_stamp_ns = -SCENE_MIN_PERIOD_NS

    def edges(self, q_rad: np.ndarray, X_GO: np.ndarray | None) -> list[FrameEdge]:
        """The frame tree for encoder (motor) angles q_rad: the links where the deflection model puts them."""
        edges = self._static + link_edges(self.arm.q_link(q_rad), self.arm.params)
        if X_GO is not None:
            edges.append(FrameEdge(GRIPPER, PART, X_GO))
        return edges

    def on_cycle(self, sensor_frame: SensorFrame, X_GO: np.ndarray | None) -> bool:
        """Publish what is due at this frame's sim time; True if anything was sent."""
        stamp = sensor_frame.stamp_ns
        sent = False
        slot = stamp // TF_PERIOD_NS
        if slot != self._tf_slot:  # the first frame of each 20 ms slot, also after skipped steps in real time
            self._tf_slot = slot
            self.pub_tf.put(self._tf.fill(self.arm.q_link(sensor_frame.q_rad), X_GO, stamp))
            sent = True
        gap = float(sensor_frame.gripper_width_m)
        if (self._scene_gap_m is None or abs(gap - self._scene_gap_m) >= JAW_GAP_CHANGE_M) \
                and stamp - self._scene_stamp_ns >= SCENE_MIN_PERIOD_NS:
            self._scene_gap_m, self._scene_stamp_ns = gap, stamp
            self.pub_scene.put(self._scene.scene(gap, stamp))
            sent = True
        return sent
