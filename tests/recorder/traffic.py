"""Synthetic cell traffic with known counts: three 500 Hz small streams and 30 Hz 640x480 depth.

Run as a script it is a separate publisher process: it waits until a subscriber matches every key,
publishes ``--steps`` emulator steps (2 ms of sim time each) as fast as the transport takes them
(or paced with --realtime-factor), and prints a JSON object with the count per key.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from binpick import codec, keys
from binpick.msgs.v1 import sensors_pb2

STEP_NS = 2_000_000  # 2 ms control cycle
DEPTH_PERIOD_NS = 1_000_000_000 // 30
WIDTH, HEIGHT = 640, 480
SMALL_TOPICS = (keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE)


def small_message(topic: keys.Topic, step: int):
    """A small sensor message of emulator step ``step`` (stamp = step * 2 ms), values from the step index."""
    msg = topic.msg_type()
    msg.header.stamp_ns = step * STEP_NS
    msg.header.step = step
    msg.header.frame_id = "S"
    x = float(step)
    if topic is keys.JR3_WRENCH:
        msg.force_n.x, msg.force_n.y, msg.force_n.z = x, -x, 9.81
        msg.torque_nm.z = 0.001 * x
    elif topic is keys.ADIS_IMU:
        msg.angular_velocity_radps.x = 1e-3 * x
        msg.linear_acceleration_mps2.z = 9.81
    else:
        msg.position_rad.extend([1e-4 * x * j for j in range(6)])
        msg.velocity_radps.extend([0.0] * 6)
    return msg


def depth_steps(steps: int) -> set[int]:
    """Steps at which a 30 Hz camera delivers a frame: the first step at or after each frame time."""
    out, k = set(), 0
    while True:
        step = -(-k * DEPTH_PERIOD_NS // STEP_NS)  # ceil
        if step >= steps:
            return out
        out.add(step)
        k += 1


_BASE_MM = (1090 - (np.arange(HEIGHT)[:, None] // 8 + np.arange(WIDTH)[None, :] // 8) % 40).astype(np.uint16)


def depth_message(step: int, frame: int) -> RawImage:
    """A 16UC1 depth frame (mm) that differs per frame but compresses like a real bin scene."""
    depth_mm = _BASE_MM + np.uint16(frame % 97)
    depth_mm[frame % HEIGHT, :] = 0  # an invalid row that moves
    msg = RawImage(width=WIDTH, height=HEIGHT, encoding="16UC1", step=2 * WIDTH, frame_id="C", data=depth_mm.tobytes())
    codec.set_stamp_ns(msg, step * STEP_NS)
    return msg


def publish(session, steps: int, cell: str, realtime_factor: float | None = None, with_depth: bool = True) -> dict[str, int]:
    from binpick.transport import TypedPublisher

    pubs = {t: TypedPublisher(session, t, cell) for t in SMALL_TOPICS}
    depth_pub = TypedPublisher(session, keys.KINECT_DEPTH, cell) if with_depth else None
    frames = depth_steps(steps) if with_depth else set()
    counts = {p.key: 0 for p in pubs.values()}
    if depth_pub:
        counts[depth_pub.key] = 0
    start = time.monotonic()
    frame = 0
    for step in range(steps):
        if realtime_factor:
            delay = start + step * STEP_NS / 1e9 / realtime_factor - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        for topic, pub in pubs.items():
            pub.put(small_message(topic, step))
            counts[pub.key] += 1
        if step in frames:
            depth_pub.put(depth_message(step, frame))
            counts[depth_pub.key] += 1
            frame += 1
    return counts


def main(argv: list[str]) -> int:
    from binpick.transport import ZenohSettings, close_session, open_session
    from services.recorder.replay import wait_for_subscribers

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--cell", default=keys.DEFAULT_CELL)
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--no-depth", action="store_true")
    parser.add_argument("--realtime-factor", type=float, help="pace at this multiple of real time (default: unpaced)")
    parser.add_argument("--wait-for", action="append", metavar="KEYEXPR",
                        help="start once these key expressions have a subscriber (default: every key published)")
    parser.add_argument("--linger", type=float, default=0.5, help="seconds to keep the session open after the last put")
    args = parser.parse_args(argv)
    session = open_session(ZenohSettings(connect=(args.connect,)))
    try:
        topics = list(SMALL_TOPICS) + ([] if args.no_depth else [keys.KINECT_DEPTH])
        if not wait_for_subscribers(session, args.wait_for or [t.key(args.cell) for t in topics], 10.0):
            print("no subscriber matched within 10 s", file=sys.stderr)
            return 1
        t0 = time.monotonic()
        counts = publish(session, args.steps, args.cell, args.realtime_factor, not args.no_depth)
        wall_s = time.monotonic() - t0
        time.sleep(args.linger)
    finally:
        close_session(session)
    print(json.dumps({"counts": counts, "wall_s": wall_s}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
