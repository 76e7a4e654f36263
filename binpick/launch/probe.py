"""A tiny service for testing deployments and transport: publishes, answers ``get``, subscribes or crashes on demand.

``python -m binpick.launch.probe --name p1 [--publish N] [--pose] [--subscribe] [--crash-after S] ...``

Its messages are a known function of their index (:func:`probe_wrench`, :func:`probe_pose`), so a
receiver can check every field.
"""
from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import time

from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from binpick import keys
from binpick.msgs.v1 import sensors_pb2
from binpick.service import ServiceFrame, add_common_args
from binpick.transport import AliveWatcher, close_session

log = logging.getLogger("binpick.probe")

WRENCH_PERIOD_NS = 2_000_000  # 500 Hz sim time


def probe_wrench(i: int) -> sensors_pb2.Wrench:
    """Wrench number ``i``: every field a distinct known value."""
    msg = sensors_pb2.Wrench()
    msg.header.stamp_ns = (i + 1) * WRENCH_PERIOD_NS
    msg.header.frame_id = "S"
    msg.header.step = i + 1
    msg.force_n.x, msg.force_n.y, msg.force_n.z = 0.5 * i, -1.0 - i, 9.81
    msg.torque_nm.x, msg.torque_nm.y, msg.torque_nm.z = 0.01 * i, 0.02, -0.03 * i
    msg.linear_acceleration_mps2.x, msg.linear_acceleration_mps2.y, msg.linear_acceleration_mps2.z = 1.0, 2.0 + i, 3.0
    msg.angular_acceleration_radps2.x, msg.angular_acceleration_radps2.y, msg.angular_acceleration_radps2.z = -i, 0.25, 0.125
    return msg


def probe_pose() -> PoseInFrame:
    """The gripper pose the probe publishes with ``--pose``."""
    msg = PoseInFrame(frame_id="world")
    msg.timestamp.seconds, msg.timestamp.nanos = 12, 345_000_000
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 0.125, -0.25, 0.5
    msg.pose.orientation.w, msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z = 0.5, 0.5, -0.5, 0.5
    return msg


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick-probe", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", default="probe", help="service name (liveliness token and stats key)")
    parser.add_argument("--publish", type=int, default=0, metavar="N", help="publish N wrenches (probe_wrench(0..N-1)) on the JR3 key")
    parser.add_argument("--rate", type=float, default=500.0, help="publish rate, Hz (wall clock)")
    parser.add_argument("--wait-alive", action="append", default=[], metavar="NAME",
                        help="before publishing, wait until this liveliness token is alive (repeatable)")
    parser.add_argument("--exit-after-publish", action="store_true", help="exit 0 once the N messages are out")
    parser.add_argument("--pose", action="store_true", help="publish probe_pose() on the vision gripper-pose key (answers get)")
    parser.add_argument("--subscribe", action="store_true", help="count the wrenches received (stats counter 'received')")
    parser.add_argument("--crash-after", type=float, metavar="S", help="exit abruptly (no cleanup) after S seconds")
    parser.add_argument("--exit-code", type=int, default=3, help="exit code of --crash-after (default: %(default)s)")
    parser.add_argument("--close-session-after", type=float, metavar="S",
                        help="close the Zenoh session after S seconds and keep running (a service cut off from the cell)")
    parser.add_argument("--ignore", action="append", default=[], choices=("INT", "TERM"), help="ignore SIGINT / SIGTERM (repeatable)")
    add_common_args(parser)
    args = parser.parse_args(argv)

    with ServiceFrame.from_args(args.name, args) as frame:
        for name in args.ignore:
            sig = getattr(signal, f"SIG{name}")
            signal.signal(sig, lambda signum, _f: log.info("ignoring %s", signal.Signals(signum).name))
        if args.subscribe:
            frame.subscriber(keys.JR3_WRENCH, on_message=lambda _r: frame.stats.count("received"))
        if args.pose:
            frame.publisher(keys.GRIPPER_POSE).put(probe_pose())
        print(f"probe {args.name} ready (pid {os.getpid()})", flush=True)
        if args.publish:
            if args.wait_alive:
                watcher = AliveWatcher(frame.session, frame.cell)
                if not watcher.wait_for(set(args.wait_alive), timeout_s=15.0):
                    log.error("%s never came alive", args.wait_alive)
                    return 4
                watcher.undeclare()
            publisher = frame.publisher(keys.JR3_WRENCH)
            for i in range(args.publish):
                publisher.put(probe_wrench(i))
                frame.stats.count("published")
                if frame.wait(1.0 / args.rate):
                    break
            print(f"probe {args.name} published {args.publish}", flush=True)
            if args.exit_after_publish:
                return 0
        now = time.monotonic()
        crash_at = now + args.crash_after if args.crash_after is not None else None
        cut_at = now + args.close_session_after if args.close_session_after is not None else None
        while not frame.wait(0.02):
            if crash_at is not None and time.monotonic() >= crash_at:
                print(f"probe {args.name} crashing with exit code {args.exit_code}", flush=True)
                os._exit(args.exit_code)  # abrupt: no undeclare, no session close, like a real crash
            if cut_at is not None and time.monotonic() >= cut_at:
                cut_at = None
                close_session(frame.session)
                print(f"probe {args.name} closed its session and keeps running", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
