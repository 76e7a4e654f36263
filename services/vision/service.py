"""``binpick vision``: the vision service (the paper's Windows PC).

Keeps the latest depth frames; on a request (``vision/request``) it waits for the first n frames
at or after the request's minimum stamp (taken once the arm has left the camera's view), runs
Algorithm 1 on them and publishes the result (``vision/result``, with hypotheses, region features
and per-stage timings), the chosen pose (``vision/gripper_pose``, answering ``get``) and the
correlation map for debugging. Callbacks only enqueue; the work happens on the service's thread.
"""
from __future__ import annotations

import argparse
import logging
import queue
import time

import numpy as np

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from binpick.codec import stamp_ns
from binpick.msgs.v1 import vision_pb2
from binpick.service import ServiceFrame, add_common_args
from binpick.service.frame import single_threaded_compute
from services.vision.algorithm.kernel import GraspType
from services.vision.cell_view import VisionViewPublisher
from services.vision.engine import DepthSample, PoseRequest, VisionEngine
from services.vision.messages import correlation_image, gripper_pose_msg, result_msg

log = logging.getLogger("binpick.vision")


def depth_sample(received) -> DepthSample | None:
    img = received.msg
    if img.encoding != "16UC1":
        return None
    depth = np.frombuffer(img.data, dtype="<u2").reshape(img.height, img.step // 2)[:, : img.width]
    return DepthSample(received.seq if received.seq is not None else 0, stamp_ns(img), depth)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick vision", description=__doc__)
    add_common_args(parser)
    parser.add_argument("--gripper", default="parallel_jaw", help="gripper geometry in config/grippers/ (default: %(default)s)")
    parser.add_argument("--frames", type=int, default=3, help="frames averaged per pose, n of the paper (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="RANSAC seed (default: %(default)s)")
    parser.add_argument("--no-debug-images", action="store_true", help="do not publish the correlation map, the point cloud and the footprints")
    args = parser.parse_args(argv)
    single_threaded_compute()
    cell = load_cell()
    engine_gripper = load_gripper(args.gripper)
    engine = VisionEngine(cell, engine_gripper, n_frames=args.frames, seed=args.seed)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    with ServiceFrame.from_args("vision", args, ready_on_enter=False) as frame:
        frame.subscriber(keys.KINECT_DEPTH, on_message=inbox.put)
        frame.subscriber(keys.VISION_REQUEST, on_message=inbox.put)
        pub_result = frame.publisher(keys.VISION_RESULT)
        pub_pose = frame.publisher(keys.GRIPPER_POSE)
        pub_corr = frame.publisher(keys.VISION_CORRELATION)
        view = None if args.no_debug_images else VisionViewPublisher(frame, cell, engine_gripper)
        stats = frame.stats
        compute = stats.latency("pose_total")
        # CPU time of the thread over a request's compute: well below pose_total means vision waited
        # for a core (starved by the real-time processes and the camera), not that it is slow.
        compute_cpu = stats.latency("pose_cpu")
        # Sim-time figures of the camera stream as vision sees it (a starved renderer shows here):
        # the gap between frames (33 ms at 30 Hz) and how long after a request its newest frame was taken.
        frame_gap = stats.latency("frame_interval_sim")
        frames_wait = stats.latency("request_to_newest_frame_sim")
        last_frame_stamp_ns = None
        frame.ready()
        while not frame.stop.is_set():
            try:
                received = inbox.get(timeout=0.2)
            except queue.Empty:
                continue
            if isinstance(received.msg, vision_pb2.GripperPoseRequest):
                req = received.msg
                exclude = np.array([[p.x, p.y, p.z] for p in req.exclude_p_w]) if req.exclude_p_w else None
                engine.submit(PoseRequest(int(req.header.stamp_ns), GraspType.INNER if req.grasp_type == vision_pb2.INNER else GraspType.OUTER,
                                          int(req.n_frames), int(req.min_frame_stamp_ns), exclude, req.exclude_radius_m))
                stats.count("requests")
            else:
                sample = depth_sample(received)
                if sample is None:
                    stats.count("frames_wrong_encoding")
                    continue
                engine.add_frame(sample)
                stats.count("frames")
                if last_frame_stamp_ns is not None and sample.stamp_ns > last_frame_stamp_ns:
                    frame_gap.add((sample.stamp_ns - last_frame_stamp_ns) * 1e-6)
                last_frame_stamp_ns = sample.stamp_ns
                frame.last_stamp_ns = sample.stamp_ns
            cpu0_s = time.thread_time()
            replies = engine.ready()
            cpu_ms = 1e3 * (time.thread_time() - cpu0_s)
            for reply in replies:
                msg = result_msg(reply)
                compute.add(msg.timings.total_ms)
                compute_cpu.add(cpu_ms / len(replies))
                if reply.frames:
                    frames_wait.add((reply.frames[-1].stamp_ns - reply.request.stamp_ns) * 1e-6)
                stats.count(f"status/{reply.result.status.value}")
                if reply.result.pose is not None:
                    pub_pose.put(gripper_pose_msg(reply))
                pub_result.put(msg)
                if not args.no_debug_images:
                    image = correlation_image(reply)
                    if image is not None:
                        pub_corr.put(image)
                    view.on_reply(reply)
                log.info("pose request at %.3f s: %s %s (%.1f ms, %.1f ms CPU)", reply.request.stamp_ns * 1e-9,
                         reply.result.status.value, reply.result.reason, msg.timings.total_ms, cpu_ms / len(replies))
            if view is not None and not isinstance(received.msg, vision_pb2.GripperPoseRequest):
                view.on_frame(engine.frames[-1])  # after the replies: the point cloud never delays a pose
    return 0
