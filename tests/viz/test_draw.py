"""The recording picture: a small recording made here (tf, scene, points through the recorder's
sink) is drawn from its own messages, every entity in the frame its transforms put it in."""
from __future__ import annotations

import numpy as np

from binpick import codec, keys
from binpick.cell.cell import load_cell
from binpick.robot.parameters import RX60
from binpick.viz.cloud import decimated_points_C, point_cloud
from binpick.viz.draw import draw, tree_of
from binpick.viz.frames import cell_edges, world_poses
from binpick.viz.messages import frame_transforms
from binpick.viz.scene import cell_scene
from services.recorder.mcap_writer import McapWriter
from services.recorder.sink import SampleSink


def test_draws_a_recording_from_its_own_transforms_and_entities(tmp_path):
    cell = load_cell()
    path = tmp_path / "run.mcap"
    sink = SampleSink(McapWriter(path))
    q = np.array(RX60.q_home_rad)
    depth = np.full(cell.camera.shape, 1000, np.uint16)
    for i in range(5):
        stamp = 20_000_000 * i
        sink.add(keys.TRANSFORMS.key(), codec.encode(frame_transforms(cell_edges(cell, RX60, q + 0.05 * i), stamp)), None, 1)
        if i == 0:
            sink.add(keys.SCENE.key(), codec.encode(cell_scene(cell, RX60, 0.08, stamp)), None, 1)
            sink.add(keys.VISION_POINTS.key(), codec.encode(point_cloud(decimated_points_C(depth, cell.camera), stamp)), None, 1)
    sink.finish()
    out = tmp_path / "scene.png"
    drawn = draw(path, out, at_s=0.05)
    assert open(out, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    assert drawn["tf_stamp_s"] == 0.04  # the newest transforms at or before the instant
    assert "arm/upper_arm" in drawn["entities"] and "gripper/jaws" in drawn["entities"]
    assert drawn["points"] == 120 * 160  # all of them stand above the floor (1 m below a 1.14 m camera)
    X_W = world_poses(cell_edges(cell, RX60, q + 0.2))
    tf = frame_transforms(cell_edges(cell, RX60, q + 0.2), 0)
    np.testing.assert_allclose(tree_of(tf)["gripper_G"], X_W["gripper_G"], atol=1e-12)
