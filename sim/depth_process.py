"""Kinect frames rendered in a child process: its own interpreter, GIL and GL context.

Rendering (llvmpipe on the CPU) and the Kinect noise model take 15-20 ms per frame, half a core
at 30 Hz. In a thread they share the emulator's GIL with the 2 ms physics loop; in a process they
do not, which is what keeps the emulator in real time with the other services on a 2-core machine
(docs/design.md: rendered in a child process so the physics keeps real time).

Same interface as ``sim.depth.DepthWorker``: ``submit(qpos, k, step, stamp_ns)`` sends a snapshot
of the positions; the child runs kinematics on its own copy of the model, renders, applies the
noise model and sends the uint16 frame back; a receiver thread hands it to ``sink`` in submission
order. The frames are the ones synchronous rendering gives (same model, same seed, same stamp).
A child that dies is noticed: the next ``submit`` raises ``SimError`` with the reason.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import pickle
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np

from binpick.geometry.camera import PinholeCamera
from sim.errors import SimError
from sim.outputs import DepthFrame
from sim.sensors.kinect import KinectNoiseParams

log = logging.getLogger("binpick.sim.depth")

_STARTUP_TIMEOUT_S = 60.0
CAMERA_NICENESS = -10


@dataclass
class DepthTimings:
    """Per-frame timings (s): ``render_s``/``noise_s`` measured in the child (those of a DepthCamera),
    and ``age_s``, wall time from a frame's submission to its arrival in the parent (its latency)."""

    render_s: list[float] = field(default_factory=list)
    noise_s: list[float] = field(default_factory=list)
    age_s: list[float] = field(default_factory=list)


def _child_main(model_bytes: bytes, camera: PinholeCamera, seed: int, zfar_m: float, noise: bool,
                requests, frames, params: KinectNoiseParams | None = None) -> None:
    """The render process: requests (qpos bytes, k, step, stamp) in, (header, uint16 bytes) out."""
    from binpick.service.frame import leave_realtime_priority, single_threaded_compute
    from sim.depth import DepthCamera  # imported here: the child builds its own GL context

    # A camera is its own device: behind the drives' real-time loop (under SCHED_FIFO it pushed the
    # real-time tasks into the kernel's RT throttling, and the drives faulted), ahead of vision and
    # the recorder (at their level its frames came 0.4 s late, at 8 of 30 Hz).
    leave_realtime_priority(nice=CAMERA_NICENESS)
    single_threaded_compute()
    # The parent stops this process (close()); a Ctrl-C to the process group is the parent's to handle.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        model = pickle.loads(model_bytes)
        data = mujoco.MjData(model)
        cam = DepthCamera(model, camera, seed, zfar_m, noise=noise, params=params)
    except Exception as exc:  # reported to the parent, which raises it as a clear error
        frames.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    frames.send(("ready", None))
    try:
        while True:
            try:
                item = requests.recv()
            except EOFError:
                break
            if item is None:
                break
            qpos_bytes, k, step, stamp = item
            data.qpos[:] = np.frombuffer(qpos_bytes, dtype=np.float64)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            f = cam.frame(data, k, step, stamp)
            frames.send(("frame", (k, step, stamp, cam.render_s[-1], cam.noise_s[-1])))
            frames.send_bytes(np.ascontiguousarray(f.depth_mm).tobytes())
    finally:
        cam.close()


class DepthProcess:
    """Renders frames in a child process from snapshots of the positions (for real-time mode).

    One frame in flight by default: a frame due while the last one is still rendering is dropped,
    as a Kinect drops frames, rather than queued. With four in flight a starved renderer delivered
    every frame 210-260 ms after its stamp (median, in the running cell on 2 cores), and vision's
    n frames after a request came that much later.
    """

    def __init__(self, model: mujoco.MjModel, camera: PinholeCamera, seed: int, zfar_m: float,
                 sink: Callable[[DepthFrame], None], noise: bool = True, block_when_full: bool = False,
                 max_in_flight: int = 1, params: KinectNoiseParams | None = None):
        self.sink = sink
        self.block_when_full = block_when_full
        self.camera = camera
        self.dropped = 0
        self.cam = DepthTimings()
        self._error: str | None = None
        self._closing = False
        self._slots = threading.BoundedSemaphore(max_in_flight)
        self._submitted_s: dict[int, float] = {}
        ctx = mp.get_context("spawn")  # never fork a process that holds Zenoh and GL threads
        self._requests, child_requests = ctx.Pipe(duplex=False)[::-1]
        child_frames_recv, child_frames_send = ctx.Pipe(duplex=False)
        self._frames = child_frames_recv
        self._proc = ctx.Process(
            target=_child_main, name="binpick-depth", daemon=True,
            args=(pickle.dumps(model), camera, int(seed), float(zfar_m), bool(noise), child_requests, child_frames_send, params),
        )
        self._proc.start()
        child_requests.close()
        child_frames_send.close()
        if not self._frames.poll(_STARTUP_TIMEOUT_S):
            self._proc.kill()
            raise SimError(f"the depth render process did not start within {_STARTUP_TIMEOUT_S:.0f} s")
        kind, detail = self._frames.recv()
        if kind != "ready":
            self._proc.join(timeout=5.0)
            raise SimError(f"the depth render process failed to start: {detail}")
        self._thread = threading.Thread(target=self._receive, name="depth-recv", daemon=True)
        self._thread.start()

    def submit(self, qpos: np.ndarray, frame_index: int, step: int, stamp_ns: int) -> bool:
        """Send a frame's positions; when max_in_flight frames are pending it is dropped (and counted)
        unless block_when_full. Raises SimError when the render process has died."""
        if self._error is not None:
            raise SimError(self._error)
        if not self._slots.acquire(blocking=self.block_when_full):
            self.dropped += 1
            return False
        self._submitted_s[frame_index] = time.perf_counter()
        try:
            self._requests.send((np.ascontiguousarray(qpos, dtype=np.float64).tobytes(), frame_index, step, stamp_ns))
        except (BrokenPipeError, OSError) as exc:
            self._slots.release()
            self._error = f"the depth render process is gone ({exc}; exit code {self._proc.exitcode})"
            raise SimError(self._error) from exc
        return True

    def _receive(self) -> None:
        h, w = self.camera.height, self.camera.width
        while True:
            try:
                kind, header = self._frames.recv()
                if kind != "frame":
                    raise EOFError(f"unexpected message {kind!r}")
                buf = self._frames.recv_bytes()
            except (EOFError, OSError) as exc:
                if not self._closing:
                    self._proc.join(timeout=1.0)
                    self._error = f"the depth render process died (exit code {self._proc.exitcode}): {exc or 'end of stream'}"
                    log.error("%s", self._error)
                return
            k, step, stamp, render_s, noise_s = header
            self.cam.render_s.append(render_s)
            self.cam.noise_s.append(noise_s)
            submitted_s = self._submitted_s.pop(k, None)
            if submitted_s is not None:
                self.cam.age_s.append(time.perf_counter() - submitted_s)
            self._slots.release()
            depth_mm = np.frombuffer(buf, dtype=np.uint16).reshape(h, w)
            try:
                self.sink(DepthFrame(k, step, stamp, depth_mm))
            except Exception:  # a sink error must not stop the frames that follow
                log.exception("depth sink failed on frame %d", k)

    @property
    def alive(self) -> bool:
        return self._error is None and self._proc.is_alive()

    def close(self) -> None:
        """Let the child finish the frames it has, then stop it (killed after 5 s)."""
        self._closing = True
        try:
            self._requests.send(None)
        except (BrokenPipeError, OSError):
            pass
        self._proc.join(timeout=5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout=1.0)
        self._thread.join(timeout=5.0)
        self._requests.close()
