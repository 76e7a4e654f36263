"""``get`` between processes: a child's latest pose answers ``binpick get`` run in a third process.

The one-shot tools run as Zenoh clients (as deploy/zenoh/client.json5 does): a peer that queries
right after opening races its own gossip-discovered links and misses replies about one time in four.
"""
from __future__ import annotations

import json

from google.protobuf import json_format

from binpick import keys
from binpick.launch.probe import probe_pose
from binpick.transport import AliveWatcher

from conftest import run_binpick
from support.probes import probe_cmd, running, wait_ready

CELL = "getcell"


def test_binpick_get_prints_the_childs_latest_pose(zenoh_router, peer_session):
    watcher = AliveWatcher(peer_session, CELL)
    with running(probe_cmd("poser", zenoh_router, CELL, "--pose")) as child:
        wait_ready(child)
        assert watcher.wait_for({"poser"}, timeout_s=15.0), "the pose service never came alive"
        result = run_binpick("get", f"binpick/{CELL}/**/$*pose", "--cell", CELL, "--zenoh-mode", "client", "--connect", zenoh_router,
                             "--json", "--timeout", "3", timeout=30)
        assert child.poll() is None
    watcher.undeclare()
    lines = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    assert [line["key"] for line in lines] == [keys.GRIPPER_POSE.key(CELL)]
    (reply,) = lines
    assert reply["type"] == "foxglove.PoseInFrame"
    decoded = json_format.ParseDict(reply["msg"], type(probe_pose())())
    assert decoded == probe_pose()


def test_binpick_get_text_output_names_key_and_type(zenoh_router, peer_session):
    watcher = AliveWatcher(peer_session, CELL)
    with running(probe_cmd("poser", zenoh_router, CELL, "--pose")) as child:
        wait_ready(child)
        assert watcher.wait_for({"poser"}, timeout_s=15.0)
        result = run_binpick("get", keys.GRIPPER_POSE.key(CELL), "--zenoh-mode", "client", "--connect", zenoh_router, "--timeout", "3", timeout=30)
        every_pose = run_binpick("get", f"binpick/{CELL}/**/$*pose", "--cell", CELL, "--zenoh-mode", "client",
                                 "--connect", zenoh_router, "--timeout", "3", timeout=30)
    watcher.undeclare()
    stamp_s = probe_pose().timestamp.seconds + probe_pose().timestamp.nanos * 1e-9
    assert f"{keys.GRIPPER_POSE.key(CELL)} (foxglove.PoseInFrame, stamp {stamp_s:.3f} s sim time):" in result.stdout
    assert '"x": 0.125' in result.stdout and '"frame_id": "world"' in result.stdout
    assert "no value yet" not in result.stdout
    # the pose keys without a value are named, so a user knows the query reached them
    assert f"no value yet: {keys.GRASP_POSE.key(CELL)}, {keys.PLACE_POSE.key(CELL)}" in every_pose.stdout
