"""``binpick foxglove``'s bridge in process: a Foxglove WebSocket client subscribes and decodes what
the cell publishes, with the schema the server advertised; a latest-value key sent before the client
came (the scene) still reaches it; the server offers nothing a client could send into the cell."""
from __future__ import annotations

import threading
import time

import numpy as np

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.robot.parameters import RX60
from binpick.transport import TypedPublisher, close_session, open_session
from binpick.transport.queryable import LatestValue
from binpick.viz.frames import cell_edges
from binpick.viz.messages import frame_transforms
from binpick.viz.scene import cell_scene
from services.foxglove_bridge.bridge import FoxgloveBridge, bridged_topics
from tests.support.foxglove_ws import collect


def test_a_client_gets_tf_and_the_scene_sent_before_it_came(peer_settings):
    cell = load_cell()
    pub_session, bridge_session = open_session(peer_settings), open_session(peer_settings)
    stop = threading.Event()
    publisher = None
    try:
        scene_pub = TypedPublisher(pub_session, keys.SCENE, keys.DEFAULT_CELL)
        latest = LatestValue(pub_session, scene_pub)
        scene_pub.put(cell_scene(cell, RX60, 0.05, 1_000))  # once, before anyone looks
        tf_pub = TypedPublisher(pub_session, keys.TRANSFORMS, keys.DEFAULT_CELL)
        bridge = FoxgloveBridge(bridge_session, keys.DEFAULT_CELL, port=0)
        serving = threading.Thread(target=bridge.serve, args=(stop,), daemon=True)
        serving.start()

        def publish_tf() -> None:
            step = 0
            while not stop.is_set():
                tf_pub.put(frame_transforms(cell_edges(cell, RX60, np.full(6, 0.01 * step)), 20_000_000 * step))
                step += 1
                time.sleep(0.02)

        publisher = threading.Thread(target=publish_tf, daemon=True)
        publisher.start()
        tf_key, scene_key = keys.TRANSFORMS.key(), keys.SCENE.key()
        info, got = collect(f"ws://127.0.0.1:{bridge.port}", {tf_key: 3, scene_key: 1}, timeout_s=30)
        assert not {"clientPublish", "parameters", "parametersSubscribe", "services"} & set(info.get("capabilities", []))
        assert len(got[tf_key]) == 3 and len(got[scene_key]) == 1, {k: len(v) for k, v in got.items()}
        _, tf = got[tf_key][-1]
        assert tf.DESCRIPTOR.full_name == "foxglove.FrameTransforms"
        assert {t.child_frame_id for t in tf.transforms} >= {"base_B", "link6_L6", "gripper_G", "kinect_depth_optical"}
        log_ns, scene = got[scene_key][0]
        assert abs(log_ns - time.time_ns()) < 60e9  # log time: the wall clock
        assert {e.id for e in scene.entities} >= {"cell/bin", "arm/upper_arm", "gripper/jaws"}
        assert bridge.forwarded[tf_key] >= 3
        # nobody subscribes to the 500 Hz streams here: the bridge holds no Zenoh subscriber for them
        assert keys.JR3_WRENCH.key() not in bridge._subscribers
        assert keys.TRUTH_PARTS not in bridged_topics()
    finally:
        stop.set()
        if publisher is not None:
            publisher.join(timeout=5)  # before its session closes under a put in flight (ZError: session closed)
        bridge.close()
        latest.undeclare()
        close_session(pub_session)
        close_session(bridge_session)
