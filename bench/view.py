"""``binpick bench view``: what the view costs the services that publish it.

Times the controller's ``CellViewPublisher.on_cycle`` as the 2 ms loop runs it (after the step's
command): on the cycle that starts a 20 ms slot (the deflected link angles, the FrameTransforms
refilled, encoded and put), on the other nine (nothing due), and when the jaw gap moved (the whole
scene); and vision's point cloud (decimate, back-project, encode, put). Puts go through a real
Zenoh session to a subscriber in a second session, as in the cell. Prints median, p99 and max in
microseconds, the mean per 2 ms cycle, and writes them to a JSON file.
"""
from __future__ import annotations

import argparse
import socket

import numpy as np

from bench._microbench import report, time_calls
from binpick import keys
from binpick.cell.cell import load_cell
from binpick.service.stats import Stats
from binpick.transport import TypedPublisher, ZenohSettings, close_session, open_session
from services.estimation.arm import ArmModel
from services.estimation.cell_view import CellViewPublisher
from services.estimation.sensor_frame import SensorFrame
from services.vision.cell_view import VisionViewPublisher
from services.vision.engine import DepthSample


class _Frame:
    """The part of a ServiceFrame the publishers use, on a real Zenoh session."""

    def __init__(self, session):
        self.session = session
        self.stats = Stats("bench")

    def publisher(self, topic):
        return TypedPublisher(self.session, topic, keys.DEFAULT_CELL)


def _frames(arm: ArmModel, n: int, rng, gap_m: float = 0.08) -> list[SensorFrame]:
    z = np.zeros(3)
    q = rng.uniform(arm.params.lower * 0.7, arm.params.upper * 0.7, size=(n, 6))
    return [SensorFrame(step=i, stamp_ns=2_000_000 * i, q_rad=q[i], qd_rad_s=np.zeros(6), force_S_n=z, torque_S_nm=z,
                        a_S_jr3_mps2=z, alpha_S_jr3_radps2=z, w_I_radps=z, a_I_mps2=z, gripper_width_m=gap_m,
                        gripper_closed=False, gripper_open=True) for i in range(n)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench view", description=__doc__)
    parser.add_argument("--cycles", type=int, default=20000, help="control cycles timed (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the joint states and depth noise")
    parser.add_argument("--out", default="out/bench_view.json", help="JSON file to write the figures to")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    cell = load_cell()
    arm = ArmModel(cell)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    pub_session = open_session(ZenohSettings(connect=(), listen=(endpoint,)))
    sub_session = open_session(ZenohSettings(connect=(endpoint,)))
    received = {"n": 0}
    subs = [sub_session.declare_subscriber(keys.all_keys(), lambda _s: received.__setitem__("n", received["n"] + 1))]
    try:
        view = CellViewPublisher(_Frame(pub_session), arm)
        frames = _frames(arm, args.cycles, rng)
        X_GO = np.eye(4)
        view.on_cycle(frames[0], None)  # the first scene
        slot = [(f, X_GO) for f in frames if f.step % 10 == 0]
        other = [(f, X_GO) for f in frames if f.step % 10 != 0]
        results = {"tf_cycle": time_calls(view.on_cycle, slot), "other_cycle": time_calls(view.on_cycle, other)}
        moving = _frames(arm, 200, rng)
        for i, f in enumerate(moving):
            f.gripper_width_m = 0.08 - 0.003 * (i % 2 + 1)
            f.stamp_ns = f.step = 0
        view._tf_slot = 0

        def scene_change(f):
            view._scene_stamp_ns = -10**12  # every call is due: time the scene itself
            view.on_cycle(f, None)
        results["scene_change"] = time_calls(scene_change, [(f,) for f in moving])
        vision = VisionViewPublisher(_Frame(pub_session), cell, cell.gripper.geometry)
        depth = (1000 + rng.normal(0, 3, cell.camera.shape)).astype(np.uint16)
        samples = [(DepthSample(i, 200_000_000 * i, depth),) for i in range(300)]
        results["points_frame"] = time_calls(vision.on_frame, samples)
        mean_us = (results["tf_cycle"]["median_us"] + 9 * results["other_cycle"]["median_us"]) / 10
        results["per_2ms_cycle_mean_of_medians"] = {"median_us": mean_us, "p99_us": float("nan"), "max_us": float("nan"), "calls": 0}
        return report("view", args.seed, results, args.out)
    finally:
        for s in subs:
            s.undeclare()
        close_session(sub_session)
        close_session(pub_session)


if __name__ == "__main__":
    raise SystemExit(main())
