"""Algorithm 1: a collision-free gripper pose {x, y, z, Phi} + d_a from n depth frames.

    average n frames (invalid samples excluded per pixel)                         frames.py
    the camera's pose from the markers' tops                                      marker_pose.py
    depth correction from the three markers                                       calibration.py
    height image at search resolution; closest point M_d in the bin; pixel scale s at M_d
    C = height correlated with K'_G (the gripper kernel scaled by s)              correlation.py, kernel.py
    for hypotheses = local maxima (outer) / minima (inner) of C, best first,      peaks.py
            area around each suppressed:
        evaluate: patch, Phi, d_a, tool collision                                 evaluate.py
        keep the valid ones (up to max_valid_poses)
    choose the best valid pose by grasp quality; pixel -> camera -> world         choose.py

Timings are measured with perf_counter and kept apart from every decision.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from binpick.cell.gripper import GripperGeometry
from binpick.geometry.transforms import apply_X
from services.vision.algorithm.calibration import DepthCorrection, estimate_depth_correction
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.choose import choose_pose, near_any
from services.vision.algorithm.context import GraspContext
from services.vision.algorithm.correlation import SearchImageBuilder, correlate
from services.vision.algorithm.evaluate import Evaluation, evaluate_hypothesis
from services.vision.algorithm.frames import AveragedDepth, average_frames, check_frames
from services.vision.algorithm.kernel import GraspType, KernelCache
from services.vision.algorithm.marker_pose import CameraPoseFit, camera_pose_from_markers
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.peaks import PeakQueue
from services.vision.algorithm.result import GripperPose, Hypothesis, PoseStatus, RegionFeatures, VisionResult
from services.vision.algorithm.tool_outline import ToolOutline


class _Stopwatch:
    """Time per stage (s), summed over the laps of each stage."""

    def __init__(self) -> None:
        self.t: dict[str, float] = {}
        self.start = self._last = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.t[stage] = self.t.get(stage, 0.0) + (now - self._last)
        self._last = now

    def timings(self) -> dict[str, float]:
        return {**self.t, "total": time.perf_counter() - self.start}


class GripperPoseEstimator:
    """Algorithm 1 for one cell and gripper; keeps per-camera precomputation and the kernel cache."""

    def __init__(self, cell: CellModel, gripper: GripperGeometry, params: VisionParams = VisionParams(), tool: ToolOutline | None = None):
        """tool: the outline above the jaws that must stay clear of the scene (default: the cell's
        tool if it has one, else the paper's palm rectangle)."""
        self.told_cell = cell
        self.gripper = gripper
        self.params = params
        self._tool = tool
        self.kernels = KernelCache(gripper, params.grasp)
        # X_WC from the markers (marker_pose.py), fitted to each request's frames; a request whose
        # frames do not show every marker keeps the last fit (the told extrinsics before any)
        self.extrinsics: CameraPoseFit | None = None
        self._use_cell(cell)

    def _use_cell(self, cell: CellModel) -> None:
        """Everything precomputed from the camera's pose."""
        self.cell = cell
        self.context = GraspContext.build(cell, self.gripper, self.params, self._tool)
        self.search = SearchImageBuilder(cell, self.params.search_factor)
        self.roi = cell.roi_mask(self.params.search_factor)
        # the bin-empty test leaves out the ROI's outermost ring of search pixels: the walls' edges
        # (flying pixels, the bin placed a millimetre off) stand out there in an empty bin
        self.empty_roi = self.roi.copy()
        self.empty_roi[1:-1, 1:-1] &= self.roi[:-2, 1:-1] & self.roi[2:, 1:-1] & self.roi[1:-1, :-2] & self.roi[1:-1, 2:]
        self.empty_roi[[0, -1], :] = False
        self.empty_roi[:, [0, -1]] = False

    def calibrate_extrinsics(self, avg: AveragedDepth) -> CameraPoseFit | None:
        """Fit X_WC to the markers' tops in these frames (needs every marker seen and their radii
        told); the fitted pose replaces the told one for this and later computations. Returns the fit
        the computation uses (None: the told pose)."""
        told = self.told_cell
        if not self.params.calibrate_extrinsics or told.markers_W is None or told.marker_radius_m is None:
            return None
        fit, _ = camera_pose_from_markers(avg, told.camera, told.X_WC, told.markers_W, told.marker_radius_m,
                                          min_markers=len(told.markers_W))
        if fit is not None:
            self.extrinsics = fit
            self._use_cell(replace(told, X_WC=fit.X_WC))
        return self.extrinsics

    def compute(self, frames: list[np.ndarray], exclude_p_W: np.ndarray | None = None, exclude_radius_m: float = 0.0) -> VisionResult:
        """Gripper pose from n depth frames (uint16 mm or float m, 0 = invalid). Never raises on bad frames.

        exclude_p_W (K, 3): world points (e.g. failed grasps) near which no pose may be chosen: a
        hypothesis or pose within exclude_radius_m of one of them (in x-y) is rejected.
        With params.max_valid_poses > 1 the search goes on after the first valid pose, the further
        valid ones are in the hypothesis list (with their poses) as alternatives for retries, and the
        pose returned is the best of them by grasp quality (outer grasps: how far the jaws reach below
        their contact level on the part, up to params.quality_cap_m; ties: the first evaluated).
        """
        sw = _Stopwatch()
        cam, p = self.cell.camera, self.params
        try:
            frames = list(frames)
        except TypeError:
            return VisionResult(PoseStatus.INVALID_FRAME, "frames is not a sequence of arrays", timings_s=sw.timings())
        reason = check_frames(frames, cam.shape)
        if reason:
            return VisionResult(PoseStatus.INVALID_FRAME, reason, timings_s=sw.timings())

        avg = average_frames(frames)
        sw.lap("average")

        extrinsics = self.calibrate_extrinsics(avg)
        correction = estimate_depth_correction(avg, self.cell, p.marker_window_px, p.marker_max_error_m) if self.cell.markers_W is not None else DepthCorrection()
        sw.lap("calibration")

        img = self.search.build(avg, correction)
        roi = self.roi & img.valid
        sw.lap("preprocess")
        res = VisionResult(PoseStatus.NO_VALID_POSE, correction=correction, search_factor=p.search_factor, extrinsics=extrinsics)
        if not roi.any():
            return self._finish(res, sw, PoseStatus.INVALID_FRAME, "no valid depth inside the bin")
        m_d = float(img.depth_m[roi].min())
        floor_px_m2 = (cam.pixel_scale_m(float(np.median(img.depth_m[roi]))) * p.search_factor) ** 2
        if int(np.count_nonzero(img.height_m[self.empty_roi & img.valid] > p.empty_height_m)) * floor_px_m2 < p.empty_area_m2:
            return self._finish(res, sw, PoseStatus.BIN_EMPTY, "nothing in the bin higher than the empty threshold")
        res.closest_depth_m, res.pixel_scale_m = m_d, cam.pixel_scale_m(m_d)
        pitch, kernel = self.kernels.get(res.pixel_scale_m * p.search_factor)
        sw.lap("preprocess")

        # only the bin's contents take part in the correlation: walls would outshine every part;
        # they are still seen (tall) by the footprint tests, which use the depth itself
        res.correlation = correlate(img.height_m, roi, kernel)
        sw.lap("correlation")

        queue = PeakQueue(res.correlation, roi, 1.0 if p.grasp is GraspType.OUTER else -1.0, p.min_score_m, p.suppress_radius_m / pitch)
        res.n_candidates = queue.n_candidates
        sw.lap("maxima")

        excl_xy = np.zeros((0, 2)) if exclude_p_W is None else np.asarray(exclude_p_W, dtype=float).reshape(-1, 3)[:, :2]
        too_wide: list[frozenset[tuple[int, int]]] = []  # pixels of parts found too wide for the jaws
        valid: list[tuple[GripperPose, RegionFeatures | None]] = []
        tilt_later: list[tuple[int, Callable[[], Evaluation | None]]] = []  # (hypothesis index, its tilted evaluation)
        for k in range(p.max_hypotheses):
            try:
                r, c, score = next(queue)
            except StopIteration:
                break
            sw.lap("maxima")
            u, v = img.to_full(r, c)
            depth0 = float(img.depth_m[int(round(r)), int(round(c))]) or m_d
            # where the maximum lies: with the hypothesis, valid or not (a controller pushes there)
            point_W = apply_X(self.cell.X_WC, cam.unproject(np.array([u, v]), depth0))
            hyp, feats, tilted = self._evaluate(avg, correction, u, v, score, depth0, m_d, k, point_W, excl_xy, exclude_radius_m, too_wide)
            res.hypotheses.append(replace(hyp, p_W=point_W))
            sw.lap("evaluation")
            if tilted is not None:
                tilt_later.append((len(res.hypotheses) - 1, tilted))
            if hyp.pose is not None:
                valid.append((hyp.pose, feats))
                if len(valid) >= p.max_valid_poses:
                    break
        # no vertical pose passes: the approach tilted away from a wall, best hypothesis first
        for i, tilted in tilt_later if not valid else ():
            ev = tilted()
            sw.lap("tilted")
            if ev is None or near_any(np.array([ev.pose.x_m, ev.pose.y_m]), excl_xy, exclude_radius_m):
                continue
            res.hypotheses[i] = replace(ev.hypothesis, p_W=res.hypotheses[i].p_W)
            valid.append((ev.pose, ev.features))
            if len(valid) >= p.max_valid_poses:
                break

        chosen = choose_pose(valid, p.grasp, p.quality_cap_m)
        if chosen is not None:
            res.pose, res.features = chosen
            return self._finish(res, sw, PoseStatus.POSE, "")
        return self._finish(res, sw, PoseStatus.NO_VALID_POSE, "no hypothesis passed" if res.hypotheses else "no hypothesis above the score threshold")

    def _evaluate(self, avg, correction: DepthCorrection, u: float, v: float, score: float, depth0: float, m_d: float, k: int,
                  point_W: np.ndarray, excl_xy: np.ndarray, exclude_radius_m: float, too_wide: list[frozenset[tuple[int, int]]]
                  ) -> tuple[Hypothesis, RegionFeatures | None, Callable[[], Evaluation | None] | None]:
        """One hypothesis: skipped near a failed grasp or on a part already found too wide, else
        evaluated (evaluate.py); a pose near a failed grasp is refused too. The third element: the
        tilted approach's evaluation of it, for later (None: not a candidate)."""
        nan = float("nan")
        if len(excl_xy) and near_any(point_W[:2], excl_xy, exclude_radius_m):
            return Hypothesis((u, v), score, nan, nan, "excluded: near a failed grasp"), None, None
        if any((int(round(v)), int(round(u))) in region for region in too_wide):
            return Hypothesis((u, v), score, nan, nan, "on a part already found wider than the open jaws"), None, None
        try:
            ev = evaluate_hypothesis(self.context, avg, correction, u, v, score, depth0, m_d, k)
        except Exception as exc:  # a bug must not take the cell down: the hypothesis says what happened
            return Hypothesis((u, v), score, nan, nan, f"internal error: {exc!r}"), None, None
        if ev.too_wide_px is not None:
            too_wide.append(ev.too_wide_px)
        hyp = ev.hypothesis
        if hyp.pose is not None and near_any(np.array([hyp.pose.x_m, hyp.pose.y_m]), excl_xy, exclude_radius_m):
            return Hypothesis(hyp.pixel, hyp.score_m, hyp.phi_rad, hyp.d_a_m, "excluded: near a failed grasp"), None, None
        return hyp, ev.features, _guarded(ev.tilted, u, v, score) if ev.tilted is not None else None

    @staticmethod
    def _finish(res: VisionResult, sw: _Stopwatch, status: PoseStatus, reason: str) -> VisionResult:
        res.status, res.reason = status, reason
        res.timings_s = sw.timings()
        return res


def _guarded(tilted: Callable[[], Evaluation | None], u: float, v: float, score: float) -> Callable[[], Evaluation | None]:
    """``tilted`` that never raises: a bug in it leaves the hypothesis as the vertical test left it."""
    def run() -> Evaluation | None:
        try:
            return tilted()
        except Exception:
            return None
    return run


def compute_gripper_pose(
    frames: list[np.ndarray], cell: CellModel, gripper: GripperGeometry, params: VisionParams = VisionParams()
) -> VisionResult:
    """Algorithm 1 on n depth frames (uint16 mm or float m, 0 = invalid) for one cell and gripper."""
    return GripperPoseEstimator(cell, gripper, params).compute(frames)
