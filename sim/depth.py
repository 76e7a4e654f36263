"""Kinect depth rendering: MuJoCo's depth buffer -> optical z (m) -> Kinect model -> uint16 mm.

MuJoCo's Renderer returns the planar distance along the camera's viewing axis (its -z), which is
the optical frame's z_C; pixels beyond the far plane come back as the far distance and are set
to 0 here (no return). Frame k of a camera at ``rate_hz`` is taken at the first step whose time is
at or after k / rate_hz (integer arithmetic, so the schedule is exact and deterministic).
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Callable

import mujoco
import numpy as np

from binpick.geometry.camera import PinholeCamera
from sim.outputs import DepthFrame
from sim.sensors.kinect import KinectDepthModel, KinectNoiseParams


def frame_step(frame_index: int, steps_per_s: int, rate_hz: int) -> int:
    """Step index of depth frame k: ceil(k * steps_per_s / rate_hz)."""
    return (frame_index * steps_per_s + rate_hz - 1) // rate_hz


class DepthCamera:
    """Renders the model's ``kinect`` camera and applies the Kinect noise model."""

    def __init__(self, model: mujoco.MjModel, camera: PinholeCamera, seed: int, zfar_m: float,
                 noise: bool = True, params: KinectNoiseParams | None = None):
        self.model = model
        self.camera = camera
        self.renderer = mujoco.Renderer(model, camera.height, camera.width)
        self.renderer.enable_depth_rendering()
        self.cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "kinect")
        self.scene_option = mujoco.MjvOption()
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_FOG, mujoco.mjtRndFlag.mjRND_HAZE):
            self.renderer.scene.flags[flag] = False
        self.zfar_m = zfar_m
        self.kinect = KinectDepthModel(camera, seed, params or KinectNoiseParams()) if noise else None
        self.render_s: list[float] = []
        self.noise_s: list[float] = []

    def render_true_m(self, data: mujoco.MjData) -> np.ndarray:
        """Noise-free optical depth z_C (float32, m), 0 where nothing is within the far plane."""
        t0 = time.perf_counter()
        self.renderer.update_scene(data, camera=self.cam_id, scene_option=self.scene_option)
        z = self.renderer.render().astype(np.float32, copy=True)
        z[z >= 0.999 * self.zfar_m] = 0.0
        self.render_s.append(time.perf_counter() - t0)
        return z

    def frame(self, data: mujoco.MjData, frame_index: int, step: int, stamp_ns: int) -> DepthFrame:
        z = self.render_true_m(data)
        t0 = time.perf_counter()
        if self.kinect is not None:
            mm = self.kinect.apply(z, stamp_ns)
        else:
            mm = np.where(z > 0.0, np.round(z * 1000.0), 0.0).astype(np.uint16)
        self.noise_s.append(time.perf_counter() - t0)
        return DepthFrame(frame_index, step, stamp_ns, mm)

    def close(self) -> None:
        self.renderer.close()


class DepthWorker:
    """Renders frames in a thread from snapshots of the positions (for real-time mode).

    ``submit`` copies qpos; the worker runs kinematics on its own MjData and renders, in submission
    order, so frames are the same as synchronous rendering would give.
    """

    def __init__(self, model: mujoco.MjModel, camera: PinholeCamera, seed: int, zfar_m: float,
                 sink: Callable[[DepthFrame], None], noise: bool = True, block_when_full: bool = False,
                 params: KinectNoiseParams | None = None):
        self.model = model
        self.block_when_full = block_when_full
        self.data = mujoco.MjData(model)
        self.sink = sink
        self._q: queue.Queue = queue.Queue(maxsize=4)
        self._cam_args = (camera, seed, zfar_m, noise, params)
        self.dropped = 0
        self.cam: DepthCamera | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="depth", daemon=True)
        self._thread.start()
        self._ready.wait()

    def submit(self, qpos: np.ndarray, frame_index: int, step: int, stamp_ns: int) -> bool:
        """Queue a frame; when the queue is full it is dropped (and counted) unless block_when_full."""
        item = (qpos.copy(), frame_index, step, stamp_ns)
        if self.block_when_full:
            self._q.put(item)
            return True
        try:
            self._q.put_nowait(item)
            return True
        except queue.Full:
            self.dropped += 1
            return False

    def _run(self) -> None:
        # The GL context must be made in the thread that renders.
        self.cam = DepthCamera(self.model, *self._cam_args)
        self._ready.set()
        while True:
            item = self._q.get()
            if item is None:
                break
            qpos, k, step, stamp = item
            self.data.qpos[:] = qpos
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_camlight(self.model, self.data)
            self.sink(self.cam.frame(self.data, k, step, stamp))
        self.cam.close()

    def close(self) -> None:
        self._q.put(None)
        self._thread.join(timeout=5.0)
