"""The scene's entities sit in frames of the tree, the jaws at the gap they are given; the point
cloud is the depth image decimated, back in the pixels it came from; footprints carry the reason."""
from __future__ import annotations

import numpy as np
import pytest
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion

from binpick import codec, keys
from binpick.cell.cell import load_cell
from binpick.geometry.transforms import make_X
from binpick.msgs.convert import R_from_quat
from binpick.robot.parameters import RX60
from binpick.viz import frames
from binpick.viz.cloud import decimated_points_C, point_cloud, points_of
from binpick.viz.footprints import HypothesisView, footprints
from binpick.viz.scene import cell_scene

CELL = load_cell()


def _pos(pose) -> np.ndarray:
    return np.array([pose.position.x, pose.position.y, pose.position.z])


@pytest.mark.parametrize("gap_m", [0.004, 0.03, 0.08])
def test_jaws_stand_at_the_gap(gap_m):
    scene = cell_scene(CELL, RX60, gap_m, 5)
    jaws = next(e for e in scene.entities if e.id == "gripper/jaws")
    assert jaws.frame_id == frames.GRIPPER and len(jaws.cubes) == 2
    x = sorted(_pos(c.pose)[0] for c in jaws.cubes)
    thickness = jaws.cubes[0].size.x
    assert x[1] - x[0] - thickness == pytest.approx(gap_m, abs=1e-12)  # inner faces gap_m apart
    assert dict((m.key, m.value) for m in jaws.metadata)["gap_mm"] == f"{1000 * gap_m:.1f}"


def test_every_entity_hangs_on_a_frame_of_the_tree_and_every_link_is_drawn():
    scene = cell_scene(CELL, RX60, 0.05, 7)
    tree = {frames.WORLD, frames.CAMERA, *frames.ARM_FRAMES}
    assert {e.frame_id for e in scene.entities} <= tree
    assert {e.frame_id for e in scene.entities} >= {frames.BASE, *frames.LINKS, frames.GRIPPER}
    assert all(e.frame_locked for e in scene.entities)
    assert len({e.id for e in scene.entities}) == len(scene.entities)
    assert codec.stamp_ns(codec.decode(keys.SCENE.msg_type, codec.encode(scene))) == 7


def test_bin_walls_surround_the_bin_floor():
    scene = cell_scene(CELL, RX60, 0.05, 0)
    bin_ = next(e for e in scene.entities if e.id == "cell/bin")
    centres = np.array([_pos(c.pose) for c in bin_.cubes])
    c = CELL.bin.floor_centre_W
    half = 0.5 * CELL.bin.inner_size_m
    walls = centres[1:]
    assert np.allclose(np.sort(np.abs(walls[:, 0] - c[0]))[2:], half[0] + 0.5 * CELL.bin.wall_thickness_m)
    assert np.allclose(np.sort(np.abs(walls[:, 1] - c[1]))[2:], half[1] + 0.5 * CELL.bin.wall_thickness_m)


def test_point_cloud_is_the_decimated_depth_back_in_its_pixels():
    cam = CELL.camera
    rng = np.random.default_rng(1)
    depth = rng.integers(900, 1100, size=cam.shape).astype(np.uint16)
    depth[::7, ::3] = 0  # invalid pixels are left out
    pts = decimated_points_C(depth, cam, stride=4)
    sub = depth[::4, ::4]
    assert len(pts) == int((sub > 0).sum()) <= depth.size // 16
    msg = codec.decode(keys.VISION_POINTS.msg_type, codec.encode(point_cloud(pts, 42)))
    assert msg.frame_id == frames.CAMERA and codec.stamp_ns(msg) == 42
    back = points_of(msg)
    np.testing.assert_allclose(back, pts)
    uv = cam.project(back.astype(float))
    v, u = np.nonzero(sub > 0)
    np.testing.assert_allclose(uv, np.stack([4 * u, 4 * v], axis=1), atol=1e-3)
    np.testing.assert_allclose(back[:, 2], sub[sub > 0] * 1e-3, rtol=1e-6)


def test_point_cloud_refuses_a_depth_image_of_another_size():
    with pytest.raises(ValueError, match="does not match"):
        decimated_points_C(np.zeros((10, 10), np.uint16), CELL.camera)


def test_footprints_say_why_a_hypothesis_was_rejected():
    X_WG = make_X(np.diag([1.0, -1.0, -1.0]), [0.36, 0.0, 0.1])
    hyps = [HypothesisView(0, X_WG, X_WG[:3, 3], "", 0.02, 0.03, (320.0, 240.0), chosen=True),
            HypothesisView(1, None, np.array([0.3, 0.1, 0.08]), "collision with the bin wall", 0.01, 0.0, (100.0, 50.0))]
    update = codec.decode(keys.VISION_FOOTPRINTS.msg_type, codec.encode(footprints(hyps, CELL.gripper.geometry, 99, "pose")))
    assert update.deletions[0].type == SceneEntityDeletion.ALL  # the last request's entities go
    meta = [{m.key: m.value for m in e.metadata} for e in update.entities]
    assert meta[0]["verdict"] == "chosen" and meta[0]["reason"] == "valid"
    assert meta[1]["verdict"] == "rejected" and meta[1]["reason"] == "collision with the bin wall"
    assert update.entities[1].texts[0].text == "collision with the bin wall"
    # the chosen pose's jaws: open, either side of the TCP across x_G, above it along -z_G
    jaws = [_pos(c.pose) for c in update.entities[0].cubes]
    g = CELL.gripper.geometry
    assert abs(jaws[0][0] - jaws[1][0]) == pytest.approx(g.gap_max_m + g.jaw_thickness_m)
    assert all(p[2] == pytest.approx(0.1 + 0.5 * g.finger_length_m) for p in jaws)
    arrow = update.entities[0].arrows[0]
    o = arrow.pose.orientation
    np.testing.assert_allclose(R_from_quat(o.w, o.x, o.y, o.z)[:, 0], X_WG[:3, 2], atol=1e-12)  # along the approach
