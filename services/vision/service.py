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
from binpick.errors import MalformedMessage
from binpick.msgs.convert import depth_mm
from binpick.msgs.v1 import vision_pb2
from binpick.service import ServiceFrame, add_common_args
from binpick.service.frame import single_threaded_compute
from services.vision.algorithm.kernel import GraspType
from services.vision.cell_view import VisionViewPublisher
from services.vision.engine import DepthSample, PoseRequest, VisionEngine
from services.vision.messages import correlation_image, gripper_pose_msg, result_msg

log = logging.getLogger("binpick.vision")
# messages taken from the inbox before the ready requests are computed (frames come at 30 Hz:
# a batch this long is a flood of requests)
MAX_BATCH = 4096


def depth_sample(received, shape_px: tuple[int, int]) -> DepthSample:
    """A depth frame as vision uses it, or :class:`MalformedMessage`: 16UC1 millimetres of the
    camera's size (the codec has checked that its rows hold whole pixels of the stated step)."""
    img = received.msg
    if img.encoding != "16UC1":
        raise MalformedMessage(f"depth frame encoded {img.encoding!r}, not 16UC1 millimetres", "image_encoding")
    if (img.height, img.width) != shape_px:
        raise MalformedMessage(f"depth frame of {img.width} x {img.height} px from a {shape_px[1]} x {shape_px[0]} px camera",
                               "image_shape")
    depth = depth_mm(img)
    return DepthSample(received.seq if received.seq is not None else 0, stamp_ns(img), depth)


class VisionService:
    """What vision does with each message it takes, apart from Zenoh: depth frames into the
    engine, requests queued, replies computed and handed to ``publish(reply, cpu_ms)``.

    A depth stream that starts over (a new sender, or stamps going back: a restarted emulator)
    starts a new pile: frames of the old one are dropped, and so are requests that only frames
    from the old one's clock could answer. ``on_frame(sample)`` (the point cloud for the view) is
    called after the replies, so it never delays a pose."""

    def __init__(self, engine: VisionEngine, frame: ServiceFrame, shape_px: tuple[int, int], publish, on_frame=None):
        self.engine = engine
        self.frame = frame
        self.stats = frame.stats
        self.shape_px = shape_px
        self.publish = publish
        self.on_frame = on_frame
        # Sim-time figures of the camera stream as vision sees it (a starved renderer shows here):
        # the gap between frames (33 ms at 30 Hz) and how long after a request its newest frame was taken.
        self.frame_gap = self.stats.latency("frame_interval_sim")
        self.last_frame_stamp_ns: int | None = None

    def handle(self, received) -> None:
        self.handle_all([received])

    def handle_all(self, batch: list) -> None:
        """Take every message of ``batch`` (what queued while the last pose was computed), then
        compute the requests that are ready once: a burst of requests waits as one per sender."""
        sample = None
        for received in batch:
            sample = self._take(received) or sample
        cpu0_s = time.thread_time()
        for reply in self.engine.ready_iter():  # each published as soon as it is computed
            self.publish(reply, 1e3 * (time.thread_time() - cpu0_s))
            cpu0_s = time.thread_time()
        if sample is not None and self.on_frame is not None:
            self.on_frame(sample)

    def _take(self, received) -> DepthSample | None:
        """A request into the engine's queue, or a depth frame into its ring (returned)."""
        if isinstance(received.msg, vision_pb2.GripperPoseRequest):
            req = received.msg
            exclude = np.array([[p.x, p.y, p.z] for p in req.exclude_p_w]) if req.exclude_p_w else None
            replaced = self.engine.submit(PoseRequest(int(req.header.stamp_ns), GraspType.INNER if req.grasp_type == vision_pb2.INNER
                                                      else GraspType.OUTER, int(req.n_frames), int(req.min_frame_stamp_ns), exclude,
                                                      req.exclude_radius_m, received.sender))
            self.stats.count("requests")
            if replaced:
                self.stats.count("requests_superseded")
            return None
        try:
            sample = depth_sample(received, self.shape_px)
        except MalformedMessage as exc:
            self.frame.drops.add(received.key, str(exc), exc.reason)
            return None
        if received.new_stream or (self.last_frame_stamp_ns is not None and sample.stamp_ns < self.last_frame_stamp_ns):
            dropped = self.engine.restart(sample.stamp_ns)
            self.stats.count("depth_stream_restarts")
            log.warning("the depth stream started over at %.3f s (a restarted camera): %d old requests dropped",
                        sample.stamp_ns * 1e-9, dropped)
            self.last_frame_stamp_ns = None
        self.engine.add_frame(sample)
        self.stats.count("frames")
        if self.last_frame_stamp_ns is not None and sample.stamp_ns > self.last_frame_stamp_ns:
            self.frame_gap.add((sample.stamp_ns - self.last_frame_stamp_ns) * 1e-6)
        self.last_frame_stamp_ns = sample.stamp_ns
        self.frame.last_stamp_ns = sample.stamp_ns
        return sample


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
    gripper = load_gripper(args.gripper)
    engine = VisionEngine(cell, gripper, n_frames=args.frames, seed=args.seed)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    with ServiceFrame.from_args("vision", args, ready_on_enter=False) as frame:
        frame.subscriber(keys.KINECT_DEPTH, on_message=inbox.put)
        frame.subscriber(keys.VISION_REQUEST, on_message=inbox.put)
        pub_result = frame.publisher(keys.VISION_RESULT)
        pub_pose = frame.publisher(keys.GRIPPER_POSE)
        pub_corr = frame.publisher(keys.VISION_CORRELATION)
        view = None if args.no_debug_images else VisionViewPublisher(frame, cell, gripper)
        stats = frame.stats
        compute = stats.latency("pose_total")
        # CPU time of the thread over a request's compute: well below pose_total means vision waited
        # for a core (starved by the real-time processes and the camera), not that it is slow.
        compute_cpu = stats.latency("pose_cpu")
        frames_wait = stats.latency("request_to_newest_frame_sim")

        def publish(reply, cpu_ms: float) -> None:
            msg = result_msg(reply)
            compute.add(msg.timings.total_ms)
            compute_cpu.add(cpu_ms)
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
                     reply.result.status.value, reply.result.reason, msg.timings.total_ms, cpu_ms)

        service = VisionService(engine, frame, (cell.camera.height, cell.camera.width), publish,
                                on_frame=view.on_frame if view is not None else None)
        frame.ready()
        while not frame.stop.is_set():
            try:
                batch = [inbox.get(timeout=0.2)]
            except queue.Empty:
                continue
            while len(batch) < MAX_BATCH:
                try:
                    batch.append(inbox.get_nowait())
                except queue.Empty:
                    break
            service.handle_all(batch)
    return 0
