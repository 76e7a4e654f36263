"""``binpick sim`` in lockstep over Zenoh: it waits for each step's command, publishes every sensor
stream with the step's stamp and index, depth at 30 Hz, and a refused setpoint as a fault."""

import subprocess
import time

import numpy as np

from binpick import keys
from binpick.msgs.v1 import robot_pb2
from binpick.transport import TypedPublisher, TypedSubscriber
from tests.conftest import binpick_cmd


def test_lockstep_service_round_trip(zenoh_router, peer_session):
    cell = "simtest"
    subs = {t: TypedSubscriber(peer_session, t.key(cell), t)
            for t in (keys.JOINT_STATE, keys.JR3_WRENCH, keys.ADIS_IMU, keys.GRIPPER_STATE, keys.ROBOT_STATE,
                      keys.KINECT_DEPTH, keys.TRUTH_GRASP)}
    pub = TypedPublisher(peer_session, keys.ROBOT_COMMAND, cell)
    proc = subprocess.Popen(binpick_cmd("sim", "--scenario", "empty", "--mode", "lockstep", "--seed", "1",
                                        "--cell", cell, "--connect", zenoh_router, "--duration", "0.08",
                                        "--wait-for", "none"),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        steps_seen = []
        deadline = time.monotonic() + 60
        q = None
        while len(steps_seen) < 41 and time.monotonic() < deadline:
            r = subs[keys.JOINT_STATE].get(timeout_s=1.0)
            if r is None:
                assert proc.poll() is None, proc.stdout.read()
                continue
            step = r.msg.header.step
            steps_seen.append(step)
            if q is None:
                q = np.array(r.msg.position_rad)
            target = q.copy()
            if step == 20:
                target[0] = 10.0  # past joint 1's limit: refused
            # only a command that asks leaves a fault (the controller asks after it has planned again)
            cmd = robot_pb2.RobotCommand(position_rad=target.tolist(), reset_fault=step == 21)
            cmd.header.step, cmd.header.stamp_ns = step, r.msg.header.stamp_ns
            pub.put(cmd)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert steps_seen == list(range(41))
    time.sleep(0.3)
    got = {}
    for t in (keys.JR3_WRENCH, keys.ADIS_IMU, keys.GRIPPER_STATE, keys.ROBOT_STATE, keys.TRUTH_GRASP):
        msgs = got[t] = [x.msg for x in subs[t].drain()]
        assert [m.header.step for m in msgs] == list(range(41)), t.suffix
        assert all(m.header.stamp_ns == 2_000_000 * m.header.step for m in msgs)
    states = got[keys.ROBOT_STATE]
    assert states[20].fault.code == robot_pb2.RobotFault.NONE
    assert states[21].fault.code == robot_pb2.RobotFault.JOINT_LIMIT and "joint 1" in states[21].fault.message
    assert states[22].fault.code == robot_pb2.RobotFault.NONE  # the next feasible setpoint, asking, clears it
    # the refused setpoint is not the one held: the drives report the one before it (where a new plan starts)
    assert np.allclose(states[21].commanded_position_rad, q, atol=1e-12)
    assert states[-1].commands_refused == 1 and states[-1].commands_held == 0
    depth = [x.msg for x in subs[keys.KINECT_DEPTH].drain()]
    assert [d.timestamp.nanos for d in depth] == [0, 34_000_000, 68_000_000]
    assert depth[0].encoding == "16UC1" and depth[0].width == 640 and depth[0].height == 480
