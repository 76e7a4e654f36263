"""Algorithm 1: a collision-free gripper pose {x, y, z, Phi} + d_a from n depth frames.

    average n frames (invalid samples excluded per pixel)
    depth correction from the three markers
    height image at search resolution; closest point M_d in the bin; pixel scale s at M_d
    C = height correlated with K'_G (the gripper kernel scaled by s)
    for hypotheses = local maxima (outer) / minima (inner) of C, best first, area around each suppressed:
        z from the averaged depth; Phi from threshold + skeleton + RANSAC line in the patch
        d_a from the jaw footprints; reject if d_a <= epsilon_p; reject if the tool above the jaws
        (palm/housing, IMU, JR3) collides; when the skeleton's Phi fails, other angles around it
        (the best by grasp quality)
        first valid one: pixel -> camera -> world, done

Timings are measured with perf_counter and kept apart from every decision.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from binpick.cell.gripper import GripperGeometry
from binpick.geometry.transforms import apply_X
from services.vision.algorithm.calibration import DepthCorrection, estimate_depth_correction
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.correlation import SearchImageBuilder, correlate
from services.vision.algorithm.footprint import JawScene, evaluate_jaws
from services.vision.algorithm.frames import AveragedDepth, average_frames, check_frames
from services.vision.algorithm.hollow import HOLLOW_REASON, hollow_between_jaws_m
from services.vision.algorithm.kernel import GraspType, KernelCache, kernel_radii_m
from services.vision.algorithm.order_stats import median, quantile
from services.vision.algorithm.orientation import OrientationEstimate, estimate_orientation
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.patch import LocalPatch, extract_patch
from services.vision.algorithm.peaks import PeakQueue
from services.vision.algorithm.ransac import fit_line_tls
from services.vision.algorithm.result import GripperPose, Hypothesis, PoseStatus, RegionFeatures, VisionResult
from services.vision.algorithm.slide import part_extent, skeleton_candidates, slide_centres
from services.vision.algorithm.tool_collision import tool_clearance
from services.vision.algorithm.tool_outline import ToolOutline
from services.vision.algorithm.transform import canonical_phi_C, pose_from_phi_C, symmetry_period_rad, wrap_angle


class _Stopwatch:
    def __init__(self) -> None:
        self.t: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.t[stage] = self.t.get(stage, 0.0) + (now - self._last)
        self._last = now


class GripperPoseEstimator:
    """Algorithm 1 for one cell and gripper; keeps per-camera precomputation and the kernel cache."""

    def __init__(self, cell: CellModel, gripper: GripperGeometry, params: VisionParams = VisionParams(), tool: ToolOutline | None = None):
        """tool: the outline above the jaws that must stay clear of the scene (default: the cell's
        tool if it has one, else the paper's palm rectangle)."""
        self.cell = cell
        self.gripper = gripper
        self.params = params
        self.kernels = KernelCache(gripper, params.grasp)
        self.search = SearchImageBuilder(cell, params.search_factor)
        self.roi = cell.roi_mask(params.search_factor)
        self.period = symmetry_period_rad(gripper.jaw_angles_deg)
        self.r_kernel_m = kernel_radii_m(gripper, params.grasp)[1]
        self.tool = tool or cell.tool or ToolOutline.palm_only(gripper)
        self._offsets_cache: dict[tuple, list[float]] = {}
        # every footprint lies within r_tool of the grasp centre (before the margins grow it)
        self.r_tool_m = max(self.tool.reach_m, gripper.outer_radius_max_m)
        grow = (params.clearance_margin_m if params.grasp is GraspType.OUTER else 0.0) + 0.004  # + pixel pad
        # the grasp centre (region centroid, then self-centred) lies within the orientation window,
        # up to r_kernel from the hypothesis; the patch holds the whole tool for centres up to
        # centre_slack of the hypothesis, a centre farther away is refused (footprint leaves the patch)
        self.r_reach_m = self.r_tool_m + grow
        self.r_patch_m = self.r_reach_m + params.centre_slack_m
        half_turns = int(round(2.0 * np.pi / self.period))
        # the jaws' symmetric equivalents the tool may take (its outline need not share the symmetry);
        # outer grasps only: an inner grasp's tool pose is what the known-part pipeline plans its
        # place motion from, and is left as the paper has it
        turns = not self.tool.symmetric() and params.grasp is GraspType.OUTER
        self.tool_turns = [k * self.period for k in range(half_turns)] if turns else [0.0]
        self.fb_px_m = cell.camera.fx * abs(params.projector_offset_x_m)
        self.projector_side = 1 if params.projector_offset_x_m >= 0 else -1

    # ------------------------------------------------------------------------------------------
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
        t_start = sw._last
        cam, p = self.cell.camera, self.params
        try:
            frames = list(frames)
        except TypeError:
            return VisionResult(PoseStatus.INVALID_FRAME, "frames is not a sequence of arrays", timings_s={"total": time.perf_counter() - t_start})
        reason = check_frames(frames, cam.shape)
        if reason:
            return VisionResult(PoseStatus.INVALID_FRAME, reason, timings_s={"total": time.perf_counter() - t_start})
        avg = average_frames(frames)
        sw.lap("average")
        correction = estimate_depth_correction(avg, self.cell, p.marker_window_px, p.marker_max_error_m) if self.cell.markers_W is not None else DepthCorrection()
        sw.lap("calibration")
        img = self.search.build(avg, correction)
        roi = self.roi & img.valid
        sw.lap("preprocess")
        res = VisionResult(PoseStatus.NO_VALID_POSE, correction=correction, search_factor=p.search_factor)
        if not roi.any():
            res.status, res.reason = PoseStatus.INVALID_FRAME, "no valid depth inside the bin"
            return self._finish(res, sw, t_start)
        if float(img.height_m[roi].max()) < p.empty_height_m:
            res.status, res.reason = PoseStatus.BIN_EMPTY, "nothing in the bin higher than the empty threshold"
            return self._finish(res, sw, t_start)
        m_d = float(img.depth_m[roi].min())
        s = cam.pixel_scale_m(m_d)
        pitch, kernel = self.kernels.get(s * p.search_factor)
        res.closest_depth_m, res.pixel_scale_m = m_d, s
        sw.lap("preprocess")
        # only the bin's contents take part in the correlation: walls would outshine every part;
        # they are still seen (tall) by the footprint tests, which use the depth itself
        C = correlate(img.height_m, roi, kernel)
        res.correlation = C
        sw.lap("correlation")
        sign = 1.0 if p.grasp is GraspType.OUTER else -1.0
        queue = PeakQueue(C, roi, sign, p.min_score_m, p.suppress_radius_m / pitch)
        res.n_candidates = queue.n_candidates
        sw.lap("maxima")
        self._too_wide: list[set[tuple[int, int]]] = []  # pixels of parts found too wide for the jaws
        self._rescued = np.zeros(cam.shape, dtype=bool)  # pixels of parts whose skeleton was tried
        excl = np.zeros((0, 2)) if exclude_p_W is None else np.asarray(exclude_p_W, dtype=float).reshape(-1, 3)[:, :2]
        n_valid = 0
        valid: list[tuple[float, int, GripperPose, RegionFeatures | None]] = []
        for k in range(p.max_hypotheses):
            try:
                r, c, score = next(queue)
            except StopIteration:
                break
            sw.lap("maxima")
            u, v = img.to_full(r, c)
            depth0 = float(img.depth_m[int(round(r)), int(round(c))]) or m_d
            point_W = apply_X(self.cell.X_WC, cam.unproject(np.array([u, v]), depth0))
            if len(excl) and self._excluded(u, v, depth0, excl, exclude_radius_m):
                res.hypotheses.append(Hypothesis((u, v), score, float("nan"), float("nan"), "excluded: near a failed grasp", p_W=point_W))
                continue
            if any((int(round(v)), int(round(u))) in region for region in self._too_wide):
                res.hypotheses.append(Hypothesis((u, v), score, float("nan"), float("nan"), "on a part already found wider than the open jaws", p_W=point_W))
                continue
            try:
                hyp, pose, feats = self._evaluate(avg, correction, u, v, score, depth0, m_d, k)
            except Exception as exc:  # a bug must not take the cell down: the hypothesis says what happened
                hyp, pose, feats = Hypothesis((u, v), score, float("nan"), float("nan"), f"internal error: {exc!r}"), None, None
            if pose is not None and len(excl) and np.min(np.hypot(*(excl - [pose.x_m, pose.y_m]).T)) <= exclude_radius_m:
                hyp, pose = Hypothesis(hyp.pixel, hyp.score_m, hyp.phi_rad, hyp.d_a_m, "excluded: near a failed grasp"), None
            res.hypotheses.append(replace(hyp, p_W=point_W))
            sw.lap("evaluation")
            if pose is not None:
                valid.append((self._quality(pose), -n_valid, pose, feats))
                n_valid += 1
                if n_valid >= p.max_valid_poses:
                    break
        if valid:
            # of the valid poses found, the one whose jaws reach deepest below their contact on the part
            _, _, pose, feats = max(valid, key=lambda v: (v[0], v[1]))
            res.status, res.pose, res.features = PoseStatus.POSE, pose, feats
        if res.pose is None:
            res.reason = "no hypothesis passed" if res.hypotheses else "no hypothesis above the score threshold"
        return self._finish(res, sw, t_start)

    def _quality(self, pose: GripperPose) -> float:
        """Ranking of valid poses (m): outer grasps by the jaws' reach below their contact level, capped
        (beyond it every grasp holds alike, and the evaluation order, best correlation first, decides)."""
        return self._quality_of(pose.d_a_m, pose.contact_level_m)

    def _excluded(self, u: float, v: float, depth0: float, excl_xy: np.ndarray, radius_m: float) -> bool:
        """True if the hypothesis pixel's world point lies within radius_m (x-y) of an excluded point."""
        cam = self.cell.camera
        p_W = apply_X(self.cell.X_WC, cam.unproject(np.array([u, v]), depth0))
        return bool(np.min(np.hypot(*(excl_xy - p_W[:2]).T)) <= radius_m)

    def _finish(self, res: VisionResult, sw: _Stopwatch, t_start: float) -> VisionResult:
        res.timings_s = dict(sw.t)
        res.timings_s["total"] = time.perf_counter() - t_start
        return res

    # ------------------------------------------------------------------------------------------
    def _patch_bounds(self, u: float, v: float, depth0: float, m_d: float) -> tuple[tuple[int, int], tuple[int, int], bool]:
        """Pixel box holding every point under the gripper's prism (radius r_patch) between M_d and depth0 + L."""
        cam = self.cell.camera
        x0, y0 = (u - cam.cx) / cam.fx * depth0, (v - cam.cy) / cam.fy * depth0
        R = self.r_patch_m
        z_far = depth0 + self.gripper.finger_length_m
        z_near = self._z_near(m_d)
        corners = np.array([[x0 + sx * R, y0 + sy * R, z] for sx in (-1, 1) for sy in (-1, 1) for z in (z_near, z_far)])
        uv = cam.project(corners)
        c0, c1 = int(np.floor(uv[:, 0].min())) - 1, int(np.ceil(uv[:, 0].max())) + 2
        r0, r1 = int(np.floor(uv[:, 1].min())) - 1, int(np.ceil(uv[:, 1].max())) + 2
        inside = c0 >= 0 and r0 >= 0 and c1 <= cam.width and r1 <= cam.height
        return (max(r0, 0), min(r1, cam.height)), (max(c0, 0), min(c1, cam.width)), inside

    def _z_near(self, m_d: float) -> float:
        """Smallest depth any relevant point can have (m): M_d, or the bin walls' top if nearer."""
        z = m_d
        if self.cell.bin.wall_top_z_m is not None:
            z = min(z, float(self.cell.X_WC[2, 3] - self.cell.bin.wall_top_z_m))
        return z - 0.005

    def _in_patch(self, patch: LocalPatch, centre_m: tuple[float, float], z_near: float, z_far: float) -> bool:
        """True if every point within r_reach of the grasp centre, between depths z_near and z_far, is
        seen by a pixel of the patch (the footprint tests are then complete)."""
        cam, R = self.cell.camera, self.r_reach_m
        x0, y0 = centre_m
        corners = np.array([[x0 + sx * R, y0 + sy * R, z] for sx in (-1, 1) for sy in (-1, 1) for z in (z_near, z_far)])
        uv = cam.project(corners)
        h, w = patch.shape
        return bool(uv[:, 0].min() >= patch.c0 and uv[:, 0].max() <= patch.c0 + w - 1
                    and uv[:, 1].min() >= patch.r0 and uv[:, 1].max() <= patch.r0 + h - 1)

    def _evaluate(self, avg: AveragedDepth, correction: DepthCorrection, u: float, v: float, score: float, depth0: float, m_d: float, k: int):
        cam, p, g = self.cell.camera, self.params, self.gripper
        nan = float("nan")

        def reject(reason: str, phi: float = nan, d_a: float = nan):
            return Hypothesis((u, v), score, phi, d_a, reason), None, None

        rows, cols, inside = self._patch_bounds(u, v, depth0, m_d)
        if not inside:
            return reject("gripper footprint leaves the image")
        patch = extract_patch(avg, self.cell, correction, rows, cols, self.fb_px_m, self.projector_side)
        rc, cc = int(round(v)) - patch.r0, int(round(u)) - patch.c0
        radius_px = int(np.ceil(self.r_kernel_m / (depth0 / cam.fx)))
        # cheap exact bound before the orientation: every footprint lies in the patch and the grasped
        # surface is no higher than the highest point near the hypothesis, so d_a <= max - min depth
        win = patch.depth_m[max(rc - radius_px, 0) : rc + radius_px + 1, max(cc - radius_px, 0) : cc + radius_px + 1]
        win_valid = patch.valid[max(rc - radius_px, 0) : rc + radius_px + 1, max(cc - radius_px, 0) : cc + radius_px + 1]
        if win_valid.any():
            d_a_bound = float(patch.depth_m.max()) - float(win[win_valid].min())
            if d_a_bound <= g.epsilon_p_m:
                return reject(f"approach depth <= {d_a_bound * 1000:.1f} mm <= epsilon_p (bound)", nan, d_a_bound)
        # a part region never holds the bin's walls (their tops can be as high as a part against them;
        # they stay obstacles for every footprint); the margin covers the camera's calibration error
        inside = self.cell.inside_bin(patch.X_m, patch.Y_m, patch.depth_m, p.wall_margin_m) if p.grasp is GraspType.OUTER else None
        if inside is not None and p.snap_radius_m > 0.0:
            rc, cc = self._snap_off_floor(patch, inside, rc, cc, depth0)
        # the paper's region at the hypothesis first; when it is wider than the open jaws, or the jaws
        # placed on it hit something, it may be the part merged with a touching neighbour a little
        # lower: then tighter regions (only the top of the pile there) get their own axis, centre and
        # jaws; every footprint test still sees the full depth
        depths = (p.region_depth_m,) + tuple(d for d in p.split_region_depths_m if d < p.region_depth_m) if p.grasp is GraspType.OUTER else (p.region_depth_m,)
        for i_depth, region_depth in enumerate(depths):
            rng = np.random.default_rng(np.random.SeedSequence([p.seed, k] + ([i_depth] if i_depth else [])))
            out = self._orient_and_fit(patch, rc, cc, radius_px, rng, u, v, score, depth0, region_depth, inside, m_d)
            # (a hollow between the jaws may be two parts merged into one region: the top one alone next)
            if out[0] is not None or not (out[1] == "part wider than the open jaws" or out[1].startswith("approach depth")
                                          or out[1].startswith(HOLLOW_REASON)):
                break
        best, last_reason, last_phi, last_da, est, z_top = out
        if best is None:
            if last_reason == "part wider than the open jaws":
                # other maxima on the same part find the same region (and axis, or all axes tried)
                rr, cc = np.nonzero(est.region)
                self._too_wide.append((set(zip((rr + patch.r0).tolist(), (cc + patch.c0).tolist()))))
            return reject(last_reason, last_phi, last_da)
        phi, d_a, (x_c, y_c), level = best
        p_C = np.array([x_c, y_c, z_top])
        X_WG, phi_W = pose_from_phi_C(self.cell.X_WC, p_C, phi, self.period)
        uv = cam.project(p_C)
        pose = GripperPose(X_WG, float(X_WG[0, 3]), float(X_WG[1, 3]), float(X_WG[2, 3]), phi_W, float(d_a), (float(uv[0]), float(uv[1])), float(z_top), p.grasp.value,
                           float(level))
        feats = self._features(patch, est)
        return Hypothesis((u, v), score, phi_W, float(d_a), "", pose), pose, feats

    def _snap_off_floor(self, patch: LocalPatch, inside: np.ndarray, rc: int, cc: int, depth0: float) -> tuple[int, int]:
        """Outer grasps: a hypothesis on the bin floor (a maximum of C can lie in the gap beside a
        narrow part: the kernel's centre weight is broad) moves to the highest pixel inside the bin
        within snap_radius_m, when that one is a part (higher than the empty threshold)."""
        p = self.params
        ok = patch.valid & inside
        here = ok[max(rc - 2, 0) : rc + 3, max(cc - 2, 0) : cc + 3]
        h_here = patch.height_m[max(rc - 2, 0) : rc + 3, max(cc - 2, 0) : cc + 3][here]
        if len(h_here) and quantile(h_here, 0.8) >= p.empty_height_m:
            return rc, cc
        rad = int(np.ceil(p.snap_radius_m / (depth0 / self.cell.camera.fx)))
        r0, c0 = max(rc - rad, 0), max(cc - rad, 0)
        hw = np.where(ok[r0 : rc + rad + 1, c0 : cc + rad + 1], patch.height_m[r0 : rc + rad + 1, c0 : cc + rad + 1], -np.inf)
        yy, xx = np.mgrid[r0 : r0 + hw.shape[0], c0 : c0 + hw.shape[1]]
        hw = np.where((yy - rc) ** 2 + (xx - cc) ** 2 <= rad * rad, hw, -np.inf)
        i = int(np.argmax(hw))
        if not np.isfinite(hw.flat[i]) or hw.flat[i] < p.empty_height_m:
            return rc, cc
        return int(yy.flat[i]), int(xx.flat[i])

    def _orient_and_fit(self, patch: LocalPatch, rc: int, cc: int, radius_px: int, rng: np.random.Generator, u: float, v: float,
                        score: float, depth0: float, region_depth_m: float, inside: np.ndarray | None, m_d: float):
        """Phi from the region reaching region_depth_m below the top, then the jaws, d_a and the tool for
        it (and for the angles around it, see _angles): (best (phi_C of the tool, d_a, centre, contact
        level) or None, the skeleton angle's reason, its Phi_W, its d_a, the orientation estimate, z_top)."""
        cam, p, g = self.cell.camera, self.params, self.gripper
        nan = float("nan")
        est = estimate_orientation(
            patch, rc, cc, radius_px, p.grasp, rng, cam.fx, cam.fy, p.ransac_iterations, p.ransac_inlier_px, region_depth_m=region_depth_m,
            allowed=inside,
        )
        if est is None:
            return None, "no region at the hypothesis", nan, nan, None, None
        z_top, centre = self._surface_and_centre(patch, est, rc, cc, u, v, depth0)
        if z_top is None:
            return None, "no valid surface at the hypothesis", nan, nan, est, None
        angles = self._angles(est)
        contact = (est.region if p.grasp is GraspType.OUTER else est.solid) & patch.valid
        d_max = g.finger_length_m - p.palm_margin_m
        pad = 0.75 * z_top / cam.fx  # about half a pixel's diagonal at the grasp depth (m)
        outer = p.grasp is GraspType.OUTER
        margin = p.outer_contact_margin_m if outer else p.contact_margin_m
        clearance = p.clearance_margin_m if outer else 0.0
        scene = self._scene(patch, contact, centre, z_top + d_max, m_d)
        best, best_q = None, -np.inf
        first_reason, first_phi, first_da = "", nan, nan
        for i, phi in enumerate(angles):
            fit, reason, phi_W, d_a = self._fit_angle(scene, patch, centre, z_top, phi, d_max, margin, pad, clearance, m_d)
            if i == 0:
                first_reason, first_phi, first_da = reason, phi_W, d_a
                searchable = (reason.startswith("jaw tips reach") or "collision" in reason or reason.startswith(HOLLOW_REASON)
                              or (p.angle_search_low_d_a and reason.startswith("approach depth")))
                if fit is None and not est.ambiguous and not searchable:
                    # only jaws that could go down but not deep enough, or a tool that hits a
                    # neighbour, are turned: across its own axis the region is at its narrowest
                    # (wider there: turned jaws would close on a part merged with a neighbour), and a
                    # jaw landing on something right beside the part is a neighbour too close to
                    # tell apart (the tighter regions are next)
                    break
            if fit is None:
                continue
            q = self._quality_of(fit[1], fit[3])
            if q > best_q:
                best, best_q = fit, q
            # the skeleton's angle is the paper's choice; of the others, stop at the first that holds
            # as well as any could (quality capped); ties keep the angle nearest the skeleton's
            # (without the search: the first valid one, as the paper's fallback for no clear axis)
            if i == 0 or q >= self._quality_of(np.inf, 0.0) or p.angle_search_deg <= 0.0:
                break
        if best is not None and outer and p.slide_step_m > 0.0:
            slid = self._slide(patch, est, inside, best, centre, z_top, d_max, margin, pad, clearance, m_d)
            if slid is not None:
                best, z_top = slid
        elif best is None and outer and p.rescue_step_m > 0.0 and _rescuable(first_reason, p.rescue_low_d_a):
            # jaws that could go down here but not deep enough, or a tool that hits a neighbour: the
            # same part elsewhere along its axis (nearest its centroid first)
            slid = self._slide(patch, est, inside, None, centre, z_top, d_max, margin, pad, clearance, m_d)
            if slid is not None:
                best, z_top = slid
        if best is not None:
            return best, "", nan, nan, est, z_top
        return None, first_reason, first_phi, first_da, est, z_top

    def _slide(self, patch: LocalPatch, est: OrientationEstimate, inside: np.ndarray | None, best: tuple | None, centre: tuple[float, float],
               z_top: float, d_max: float,
               margin: float, pad: float, clearance: float, m_d: float) -> tuple[tuple, float] | None:
        """The valid grasp moved along the part's axis towards the centroid of its whole region (see
        slide.py): the candidate nearest the centroid whose jaws, d_a, overlap and tool pass at the
        grasp's closing angle and whose quality is within slide_quality_tol of the grasp's (capped);
        (fit, z_top there) or None (the grasp stays)."""
        p, cam = self.params, self.cell.camera
        solid = patch.valid & (patch.height_m >= np.float32(est.threshold_m))
        if inside is not None:
            solid &= inside
        extent = part_extent(solid, est.region)
        if best is None:
            return self._rescue_on_skeleton(patch, extent, d_max, margin, pad, clearance, m_d)
        phi_tool, d_a, centre, level = best
        # the part's axis: across the skeleton's closing direction (in C's metric x-y plane)
        axis = None if est.ambiguous else np.array([np.sin(est.phi_C_rad), -np.cos(est.phi_C_rad)])
        on_part = max(p.z_window_m, 1.5 * z_top / cam.fx)
        cands, axis_ext = slide_centres(patch.X_m, patch.Y_m, extent, centre, axis, p.slide_step_m, self.gripper.gap_max_m / 2.0, on_part)
        if not cands:
            return None
        # the window's skeleton saw only the part's piece near the hypothesis: across the whole part's
        # axis first (when it has one), then the grasp's own angle
        phis = [phi_tool]
        if axis_ext is not None:
            phi_ext = float(np.arctan2(axis_ext[1], axis_ext[0])) + np.pi / 2.0
            if abs(wrap_angle(phi_ext - phi_tool, self.period)) > np.deg2rad(2.0):
                phis.insert(0, phi_ext)
        need = min(self._quality_of(d_a, level), p.quality_cap_m) - p.slide_quality_tol_m
        part = extent & patch.valid
        pX, pY, pD = patch.X_m[part], patch.Y_m[part], patch.depth_m[part]
        base = JawScene(patch.X_m.ravel(), patch.Y_m.ravel(), patch.depth_m.ravel(), pX, pY, pD)
        for c in cands:
            near = (pX - np.float32(c[0])) ** 2 + (pY - np.float32(c[1])) ** 2 <= np.float32(p.z_window_m) ** 2
            if not near.any():
                continue
            z_c = median(pD[near])  # the grasped surface there (a tilted part's top is not level)
            scene = base.near(c, self.r_reach_m)
            for phi in phis:
                fit, _, _, _ = self._fit_angle(scene, patch, c, z_c, phi, d_max, margin, pad, clearance, m_d)
                if fit is not None and self._quality_of(fit[1], fit[3]) >= need:
                    return fit, z_c
        return None

    def _rescue_on_skeleton(self, patch: LocalPatch, extent: np.ndarray, d_max: float, margin: float, pad: float, clearance: float,
                            m_d: float) -> tuple[tuple, float] | None:
        """A grasp on the part whose jaws failed at the hypothesis: centres on the skeleton of its whole
        region (slide.skeleton_candidates), jaws closing across the skeleton there; of the valid ones
        the best by grasp quality (ties: nearest the centroid), (fit, z_top there) or None."""
        p = self.params
        rows, cols = np.nonzero(extent)
        rows, cols = rows + patch.r0, cols + patch.c0
        if self._rescued[rows, cols].mean() >= 0.5:  # this part's skeleton was tried for another hypothesis
            return None
        self._rescued[rows, cols] = True
        cands = skeleton_candidates(patch.X_m, patch.Y_m, extent, p.rescue_step_m, p.rescue_step_m, p.rescue_max_candidates)
        part = extent & patch.valid
        pX, pY, pD = patch.X_m[part], patch.Y_m[part], patch.depth_m[part]
        base = JawScene(patch.X_m.ravel(), patch.Y_m.ravel(), patch.depth_m.ravel(), pX, pY, pD)
        best, best_q = None, -np.inf
        for c, axis_angle in cands:
            near = (pX - np.float32(c[0])) ** 2 + (pY - np.float32(c[1])) ** 2 <= np.float32(p.z_window_m) ** 2
            if not near.any():
                continue
            z_c = median(pD[near])
            fit, _, _, _ = self._fit_angle(base.near(c, self.r_reach_m), patch, c, z_c, axis_angle + np.pi / 2.0, d_max, margin, pad, clearance, m_d)
            if fit is None:
                continue
            q = self._quality_of(fit[1], fit[3])
            if q > best_q:
                best, best_q = (fit, z_c), q
            if q >= p.quality_cap_m:  # holds as well as any could: the one nearest the centroid
                break
        return best

    def _scene(self, patch: LocalPatch, contact: np.ndarray, centre: tuple[float, float], z_far: float, m_d: float) -> JawScene:
        """The patch's points that any footprint of any angle can reach, as a JawScene.

        Every footprint lies within r_reach of a grasp centre that self-centring keeps inside the
        region's extent (r_reg around the initial centre): only the pixels seeing that disc, between
        the nearest depth and z_far, count (the pixel box first, then the disc)."""
        cX, cY, cD = patch.X_m[contact], patch.Y_m[contact], patch.depth_m[contact]
        if not len(cX):
            return JawScene.from_patch(patch, contact)
        r_reg = float(np.sqrt(np.max((cX - np.float32(centre[0])) ** 2 + (cY - np.float32(centre[1])) ** 2)))
        R = r_reg + self.r_reach_m
        x0, y0 = centre
        corners = np.array([[x0 + sx * R, y0 + sy * R, z] for sx in (-1, 1) for sy in (-1, 1) for z in (self._z_near(m_d), z_far)])
        uv = self.cell.camera.project(corners)
        h, w = patch.shape
        c0, c1 = max(int(np.floor(uv[:, 0].min())) - patch.c0, 0), min(int(np.ceil(uv[:, 0].max())) - patch.c0 + 1, w)
        r0, r1 = max(int(np.floor(uv[:, 1].min())) - patch.r0, 0), min(int(np.ceil(uv[:, 1].max())) - patch.r0 + 1, h)
        sl = (slice(r0, r1), slice(c0, c1))
        scene = JawScene(patch.X_m[sl].ravel(), patch.Y_m[sl].ravel(), patch.depth_m[sl].ravel(), cX, cY, cD)
        return scene.near(centre, R)

    def _angles(self, est: OrientationEstimate) -> list[float]:
        """Closing angles (rad, in C) to try, the skeleton's normal first, then others nearest first.

        angle_search_deg > 0: steps of angle_step_deg up to +-angle_search_deg around it (a jaw the
        skeleton's angle puts on a neighbour may fit turned); a region with no clear axis gets the
        whole period in fallback_angles steps. angle_search_deg = 0: the skeleton's angle only
        (fallback_angles for a region with no clear axis), the first valid one."""
        p = self.params
        phi0 = est.phi_C_rad
        if p.angle_search_deg > 0.0:
            return [phi0 + d for d in self._offsets(bool(est.ambiguous))]
        if est.ambiguous:  # no clear axis: the estimate first, then the others nearest to it first
            step = self.period / p.fallback_angles
            offsets = sorted(range(p.fallback_angles), key=lambda i: min(i, p.fallback_angles - i))
            return [phi0 + i * step for i in offsets]
        return [phi0]

    def _offsets(self, ambiguous: bool) -> list[float]:
        """Angle offsets (rad) of the search: 0, +step, -step, +2 step, ... (cached per kind)."""
        p = self.params
        key = (ambiguous, p.angle_step_deg, p.angle_search_deg)
        cache = self._offsets_cache
        if key not in cache:
            # a region with no clear axis: the whole period in fallback_angles steps (as without the
            # search; most such regions are evaluated at every depth, so finer steps cost the most)
            step = self.period / p.fallback_angles if ambiguous else np.deg2rad(p.angle_step_deg)
            limit = self.period / 2.0 if ambiguous else min(np.deg2rad(p.angle_search_deg), self.period / 2.0)
            n = int(np.floor(limit / step + 1e-9))
            offsets = [0.0]
            for i in range(1, n + 1):
                for sg in (1.0, -1.0):
                    d = sg * i * step
                    # +-period/2 are one angle for the jaws: keep one
                    if all(abs(wrap_angle(d - b, self.period)) > 1e-6 for b in offsets):
                        offsets.append(d)
            cache[key] = offsets
        return cache[key]

    def _quality_of(self, d_a: float, contact_level: float) -> float:
        """Grasp quality (m) of jaws reaching d_a below the top on a part first touched contact_level
        below it (see _quality)."""
        if self.params.grasp is not GraspType.OUTER:
            return 0.0
        return min(d_a - contact_level, self.params.quality_cap_m)

    def _fit_angle(self, scene: JawScene, patch: LocalPatch, centre: tuple[float, float], z_top: float, phi: float, d_max: float,
                   margin: float, pad: float, clearance: float, m_d: float):
        """Jaws, d_a, overlap and tool for one closing angle phi (rad, in C): ((phi_C of the tool,
        d_a, centre, contact level) or None, reason, Phi_W, d_a)."""
        p, g = self.params, self.gripper
        nan = float("nan")
        outer = p.grasp is GraspType.OUTER
        jaws = evaluate_jaws(scene, centre, z_top, phi, g, p.grasp, margin, pad, clearance,
                             contacts_within_open_jaws=p.contacts_within_open_jaws)
        phi_W = self._phi_W(phi)
        if jaws.reason:
            return None, jaws.reason, phi_W, nan
        d_a = min(jaws.d_jaw_m, d_max)
        if d_a <= g.epsilon_p_m:
            return None, f"approach depth {d_a * 1000:.1f} mm <= epsilon_p", phi_W, d_a
        if outer and d_a - jaws.contact_level_m < p.min_contact_overlap_m:
            # the jaws would close on the part above its widest level and squeeze it out
            return None, f"jaw tips reach {(d_a - jaws.contact_level_m) * 1000:.1f} mm below the contact level < min overlap", phi_W, d_a
        if outer and p.max_hollow_between_jaws_m > 0.0:
            # the jaws would close on two separate walls (a ring across its bore, two parts) and hold
            # the part by two line contacts; hollow: deeper than the jaw tips or hollow_depth_m below
            # the top, whichever is shallower
            gap = hollow_between_jaws_m(scene.X_m, scene.Y_m, scene.depth_m, jaws.centre_m, phi, jaws.contact_radii_m,
                                        z_top + min(p.hollow_depth_m, d_a), g, pad)
            if gap > p.max_hollow_between_jaws_m:
                return None, f"{HOLLOW_REASON}: {gap * 1000:.1f} mm", phi_W, d_a
        if not self._in_patch(patch, jaws.centre_m, self._z_near(m_d), z_top + d_a):
            return None, "tool footprint leaves the analysed patch", phi_W, d_a
        # the pose X_WG takes (x_G in [-90, 90) deg in W); a tool whose outline is not symmetric
        # (the IMU on one side) may take a symmetric equivalent of the jaws when that side is clear
        phi_tool = canonical_phi_C(self.cell.X_WC, phi, self.period)
        # a tool part that would touch something at this d_a stops the descent that much earlier
        # (the clearance falls one for one with d_a): d_a shrinks instead of the pose being refused
        d_best, turn_best, hit = -np.inf, 0.0, ""
        for turn in self.tool_turns:
            gap, hit_k = tool_clearance(scene.X_m, scene.Y_m, scene.depth_m, self.tool, jaws.centre_m, phi_tool + turn, z_top, d_a,
                                        pad + clearance)
            d_k = d_a + min(gap, 0.0)
            if d_k > d_best:
                d_best, turn_best, hit = d_k, turn, hit_k
            if gap >= 0.0:
                break
        name = "palm" if hit in ("palm", "housing") else hit
        if d_best <= g.epsilon_p_m:
            return None, f"{name} collision", phi_W, d_a
        if outer and d_best - jaws.contact_level_m < p.min_contact_overlap_m:
            return None, f"{name} collision: jaw tips reach {(d_best - jaws.contact_level_m) * 1000:.1f} mm below the contact level", phi_W, d_best
        return (phi_tool + turn_best, d_best, jaws.centre_m, jaws.contact_level_m), "", phi_W, d_best

    def _phi_W(self, phi_C: float) -> float:
        R = self.cell.X_WC[:3, :3]
        x_W = R @ np.array([np.cos(phi_C), np.sin(phi_C), 0.0])
        return wrap_angle(float(np.arctan2(x_W[1], x_W[0])), self.period)

    def _surface_and_centre(self, patch: LocalPatch, est: OrientationEstimate, rc: int, cc: int, u: float, v: float, depth0: float):
        """Depth of the grasped surface and the initial grasp centre (X_C, Y_C) in m."""
        cam, p = self.cell.camera, self.params
        if self.params.grasp is GraspType.OUTER:
            r0, r1, c0, c1 = est.window  # the region lies inside the analysed window
            win = (slice(r0, r1), slice(c0, c1))
            part = est.region[win] & patch.valid[win]
            if not part.any():
                return None, None
            # the grasp centre: the part region's centroid (the hypothesis can sit anywhere on the
            # plateau of C that a part smaller than the kernel's centre disc produces); the gripper
            # centres itself across the part later. z: the depth at the centroid.
            x_c, y_c = float(patch.X_m[win][part].mean()), float(patch.Y_m[win][part].mean())
            pr, pc = np.nonzero(part)
            rad = max(2.0, p.z_window_m / (depth0 / cam.fx))
            near = (pr - pr.mean()) ** 2 + (pc - pc.mean()) ** 2 <= rad * rad
            depth_w = patch.depth_m[win]
            sel_d = depth_w[pr[near], pc[near]] if near.any() else depth_w[part]
            return median(sel_d), (x_c, y_c)
        walls = est.solid & patch.valid
        if not walls.any():
            return None, None
        z_top = median(patch.depth_m[walls])
        hr, hc = np.nonzero(est.region)
        uc, vc = hc.mean() + patch.c0, hr.mean() + patch.r0
        return z_top, ((uc - cam.cx) / cam.fx * z_top, (vc - cam.cy) / cam.fy * z_top)

    def _features(self, patch: LocalPatch, est: OrientationEstimate) -> RegionFeatures | None:
        """Principal direction and extent (in W) of the part region around the grasp."""
        region = (est.region if self.params.grasp is GraspType.OUTER else est.solid) & patch.valid
        if region.sum() < 3:
            return None
        p_C = np.stack([patch.X_m[region], patch.Y_m[region], patch.depth_m[region]], axis=1).astype(float)
        p_W = apply_X(self.cell.X_WC, p_C)
        xy = p_W[:, :2]
        _, major, _ = fit_line_tls(xy)
        minor = np.array([-major[1], major[0]])
        angle = wrap_angle(float(np.arctan2(major[1], major[0])), np.pi)
        d = xy - xy.mean(axis=0)
        a = d @ major
        b = d @ minor
        clipped = est.region_clipped()
        return RegionFeatures(angle, float(a.max() - a.min()), float(b.max() - b.min()), p_W.mean(axis=0), int(region.sum()), clipped)


def _rescuable(reason: str, low_d_a: bool) -> bool:
    """A reason for which the same part may hold elsewhere along its axis: the jaws reach too little
    below the contact, the tool hits something, or the part is wider than the open jaws here (an arm
    of an L or a V, a rod's shank beside its big end: elsewhere only the arm lies between the jaws);
    low_d_a: also a jaw that lands on something (d_a <= epsilon_p; not when the bound says that no
    footprint anywhere near can reach deep enough)."""
    return (reason.startswith("jaw tips reach") or "collision" in reason or reason == "part wider than the open jaws"
            or (low_d_a and reason.startswith("approach depth") and "(bound)" not in reason))


def compute_gripper_pose(
    frames: list[np.ndarray], cell: CellModel, gripper: GripperGeometry, params: VisionParams = VisionParams()
) -> VisionResult:
    """Algorithm 1 on n depth frames (uint16 mm or float m, 0 = invalid) for one cell and gripper."""
    return GripperPoseEstimator(cell, gripper, params).compute(frames)
