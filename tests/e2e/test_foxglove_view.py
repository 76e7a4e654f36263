"""Seeing the cell, end to end: ``binpick demo --lockstep --foxglove`` runs the known-part program
on one piston rod (so the recording has the SKLD too); a Foxglove WebSocket client subscribes to the
transforms, the scene, the point cloud and the footprints while it runs and decodes each with the
schema the bridge advertised; afterwards the demo's recording holds every link's transform at
50 Hz, the scene's entities, the decimated point cloud, and every topic the layout file names."""
from __future__ import annotations

import json
import re
import subprocess
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from binpick import keys
from binpick.viz import frames
from binpick.viz.cloud import points_of
from services.recorder.samples import iter_samples
from tests.conftest import REPO, binpick_cmd, free_port
from tests.support.foxglove_ws import collect

# three minutes of lockstep demo with the live bridge: a long check, run by .ci/run after the suite
pytestmark = [pytest.mark.slow, pytest.mark.long]

LAYOUT = REPO / "deploy" / "foxglove" / "binpick.json"
TF, SCENE, POINTS, FOOTPRINTS = (t.key() for t in (keys.TRANSFORMS, keys.SCENE, keys.VISION_POINTS, keys.VISION_FOOTPRINTS))
LINK_FRAMES = {frames.BASE, *frames.LINKS, frames.FLANGE, frames.JR3, frames.IMU, frames.GRIPPER, frames.CAMERA}


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("foxglove_demo")
    port = free_port()
    demo = subprocess.Popen(binpick_cmd("demo", "--lockstep", "--program", "known-parts", "--scenario", "identical_metal",
                                        "--seed", "3", "--parts", "1", "--max-sim-s", "20", "--max-wall-s", "400",
                                        "--run-dir", str(run_dir), "--foxglove", str(port)),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        info, live = collect(f"ws://127.0.0.1:{port}", {TF: 3, SCENE: 1, POINTS: 2, FOOTPRINTS: 1}, timeout_s=300)
        out, _ = demo.communicate(timeout=450)
    finally:
        if demo.poll() is None:
            demo.kill()
            demo.communicate()
    # what is checked here is the view, not the pick: a run that ends on its sim-time limit (the
    # one rod placed but not seated, the program still at work) has streamed all of it
    assert demo.returncode == 0 or "the run did not end within the time limit" in out, out
    assert "Traceback" not in out, out
    return info, live, run_dir


def _recorded(run_dir: Path) -> dict[str, list]:
    by_key: dict[str, list] = {}
    for s in iter_samples(run_dir / "demo.mcap"):
        by_key.setdefault(s.key, []).append(s)
    return by_key


def test_live_bridge_serves_transforms_scene_points_and_footprints(demo_run):
    info, live, _ = demo_run
    assert info["name"] == f"binpick {keys.DEFAULT_CELL}"
    assert len(live[TF]) == 3 and len(live[SCENE]) == 1 and len(live[POINTS]) == 2 and len(live[FOOTPRINTS]) == 1, \
        {k: len(v) for k, v in live.items()}
    _, tf = live[TF][-1]
    assert {t.child_frame_id for t in tf.transforms} >= LINK_FRAMES
    _, scene = live[SCENE][0]
    assert {e.id for e in scene.entities} >= {"cell/bin", "arm/upper_arm", "arm/forearm", "gripper/jaws"}
    _, cloud = live[POINTS][0]
    assert cloud.frame_id == frames.CAMERA and 1000 < len(points_of(cloud)) <= 640 * 480 // 16
    _, fp = live[FOOTPRINTS][0]
    assert fp.entities and all(any(m.key == "reason" for m in e.metadata) for e in fp.entities)


def test_recording_holds_every_links_transform_the_scene_and_the_point_cloud(demo_run):
    _, _, run_dir = demo_run
    rec = _recorded(run_dir)
    tfs = [keys.TRANSFORMS.msg_type.FromString(s.payload) for s in rec[TF]]
    assert all({t.child_frame_id for t in m.transforms} >= LINK_FRAMES for m in tfs)
    stamps = np.array([s.publish_time_ns for s in rec[TF]])
    assert set(np.diff(stamps)) == {20_000_000}  # 50 Hz of sim time, none missing (lockstep)
    scene_ids = {e.id for s in rec[SCENE] for e in keys.SCENE.msg_type.FromString(s.payload).entities}
    assert {f"arm/{n}" for n in ("base", "shoulder", "upper_arm", "elbow", "forearm", "wrist", "flange")} <= scene_ids
    assert {"cell/bin", "cell/dropoff", "cell/feeder", "gripper/jaws"} <= scene_ids
    clouds = rec[POINTS]
    cloud_stamps = np.array([s.publish_time_ns for s in clouds])
    assert len(clouds) >= 10 and np.diff(cloud_stamps).min() >= 200_000_000  # at most 5 Hz
    assert all(len(points_of(keys.VISION_POINTS.msg_type.FromString(s.payload))) <= 640 * 480 // 16 for s in clouds)
    # log times are the wall clock since the epoch; message stamps are sim time from 0
    first = rec[TF][0]
    assert first.log_time_ns > 1_600_000_000 * 10**9 and first.publish_time_ns < 10**12


def test_every_topic_of_the_layout_is_in_the_recording(demo_run):
    _, _, run_dir = demo_run
    text = LAYOUT.read_text()
    json.loads(text)
    named = set(re.findall(r"binpick/cell0/[a-z0-9_/]+[a-z0-9_]", text))
    assert {TF.replace("/tf", "/scene"), keys.JR3_WRENCH.key(), keys.INERTIAL_ESTIMATE.key(), keys.KINECT_DEPTH.key()} <= named
    counts = Counter(s.key for s in iter_samples(run_dir / "demo.mcap"))
    assert {t: counts[t] for t in named if counts[t] == 0} == {}
    plots = sorted(p.name for p in run_dir.glob("*.png"))
    assert plots == ["dead_time.png", "outcomes.png", "timeline.png"]
