"""One hypothesis of Algorithm 1 evaluated: the local patch, the orientation Phi, the jaws' approach
depth d_a and the tool's collision test; a valid one becomes a gripper pose.

    patch around the hypothesis (the gripper's prism from M_d down to the jaw tips)
    d_a bound: refuse at once when no footprint near could reach deep enough
    for the part region at region_depth_m, then the tighter ones (a part merged with a neighbour):
        orientation: threshold + skeleton + RANSAC line -> Phi; the grasped surface z and centre
        for Phi, then the angles around it (when the jaws went down but not deep enough):
            d_a from the jaw footprints (> epsilon_p, overlap below the contact level; thin
                parts: down to the bin floor)
            collision of the tool above the jaws (d_a shrinks to clear it)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from binpick.msgs.vision_reasons import TILTED_FACE
from services.vision.algorithm.angles import closing_angles
from services.vision.algorithm.approach_depth import approach_depth, approach_depth_bound_m, bound_reason, support_depth
from services.vision.algorithm.calibration import DepthCorrection
from services.vision.algorithm.choose import grasp_quality
from services.vision.algorithm.context import GraspContext
from services.vision.algorithm.features import region_features
from services.vision.algorithm.footprint import JawScene, evaluate_jaws, jaw_scene
from services.vision.algorithm.frames import AveragedDepth
from services.vision.algorithm.hole_tilt import hole_surface_normal_W, tilt_deg
from services.vision.algorithm.orientation import OrientationEstimate, estimate_orientation
from services.vision.algorithm.patch import LocalPatch, extract_patch, nearest_depth_m, patch_box, patch_sees
from services.vision.algorithm.result import GripperPose, Hypothesis, RegionFeatures
from services.vision.algorithm.surface import grasp_surface
from services.vision.algorithm.tilted import TiltedFit, fit_tilted, tilted_reach_m, tool_descent_along
from services.vision.algorithm.tool_collision import collision_reason, tool_descent
from services.vision.algorithm.transform import aligned_approach, canonical_phi_C, closing_angle_W, pose_from_phi_C, wrap_angle

TOO_WIDE = "part wider than the open jaws"
NAN = float("nan")


@dataclass(frozen=True)
class Fit:
    """Jaws and tool that pass at one closing angle."""

    phi_tool_C_rad: float  # x_G of the pose in C (the tool's turn included)
    d_a_m: float
    centre_m: tuple[float, float]  # (X_C, Y_C) of the self-centred grasp
    contact_level_m: float
    to_support: bool = False  # the jaws go down to the bin floor (a thin part)
    # inner grasps: the approach along the bore's axis, the normal (W, up) of the part's face around it
    face_normal_W: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Evaluation:
    """What one hypothesis gave: the hypothesis (with its pose when valid), the region's features
    for a valid one, and for a part found wider than the open jaws its pixels (full resolution),
    so that other maxima on it are skipped."""

    hypothesis: Hypothesis
    features: RegionFeatures | None = None
    too_wide_px: frozenset[tuple[int, int]] | None = None
    # a vertical approach that failed on something in the way: the tilted approach's evaluation of
    # the same part, to run when no vertical pose passes (None: not a candidate for it)
    tilted: Callable[[], "Evaluation | None"] | None = None

    @property
    def pose(self) -> GripperPose | None:
        return self.hypothesis.pose


def evaluate_hypothesis(ctx: GraspContext, avg: AveragedDepth, correction: DepthCorrection, u: float, v: float, score: float,
                        depth0_m: float, m_d: float, k: int) -> Evaluation:
    """The k-th hypothesis, at full-resolution pixel (u, v) with correlation score (m) and depth
    depth0_m, in frames whose closest point in the bin is m_d away."""
    cam, p, g = ctx.cell.camera, ctx.params, ctx.gripper

    def reject(reason: str, phi: float = NAN, d_a: float = NAN) -> Evaluation:
        return Evaluation(Hypothesis((u, v), score, phi, d_a, reason))

    z_near = nearest_depth_m(ctx.cell, m_d)
    rows, cols, inside = patch_box(cam, u, v, depth0_m, ctx.r_patch_m, z_near, depth0_m + g.finger_length_m)
    if not inside:
        return reject("gripper footprint leaves the image")
    patch = extract_patch(avg, ctx.cell, correction, rows, cols, ctx.fb_px_m, ctx.projector_side)
    rc, cc = int(round(v)) - patch.r0, int(round(u)) - patch.c0
    radius_px = int(np.ceil(ctx.r_kernel_m / (depth0_m / cam.fx)))
    bound = approach_depth_bound_m(patch, rc, cc, radius_px)
    if bound is not None and bound <= g.epsilon_p_m and not _floor_grasp_possible(ctx, patch, bound):
        return reject(bound_reason(bound), NAN, bound)
    # a part region never holds the bin's walls (their tops can be as high as a part against them;
    # they stay obstacles for every footprint), nor the floor; the margin covers the camera's
    # calibration error
    in_bin = ctx.cell.inside_bin(patch.X_m, patch.Y_m, patch.depth_m, p.wall_margin_m) if ctx.outer else None
    above_floor = patch.height_m > p.region_floor_margin_m if ctx.outer and p.region_floor_margin_m > 0.0 else None
    # the paper's region at the hypothesis first; when it is wider than the open jaws, or the jaws
    # placed on it hit something, it may be the part merged with a touching neighbour a little
    # lower: then tighter regions (only the top of the pile there) get their own axis, centre and
    # jaws; every footprint test still sees the full depth
    depths = (p.region_depth_m,) + tuple(d for d in p.split_region_depths_m if d < p.region_depth_m) if ctx.outer else (p.region_depth_m,)
    for i_depth, region_depth in enumerate(depths):
        rng = np.random.default_rng(np.random.SeedSequence([p.seed, k] + ([i_depth] if i_depth else [])))
        fit, reason, phi_W, d_a, est, z_top = orient_and_fit(ctx, patch, rc, cc, radius_px, rng, depth0_m, region_depth, in_bin, above_floor,
                                                             z_near)
        if fit is not None or not (reason == TOO_WIDE or reason.startswith("approach depth")):
            break
    if fit is None:
        too_wide = None
        if reason == TOO_WIDE:
            # other maxima on the same part find the same region (and axis, or all axes tried)
            rr, cr = np.nonzero(est.region)
            too_wide = frozenset(zip((rr + patch.r0).tolist(), (cr + patch.c0).tolist()))
        tilted = None
        if ctx.outer and p.tilt_angles_deg and est is not None and _blocked(reason):
            def tilted() -> Evaluation | None:
                fit_t = tilt_hypothesis(ctx, avg, correction, patch, est, u, v, depth0_m, z_near)
                return None if fit_t is None else _tilted_evaluation(ctx, u, v, score, fit_t, patch, est)
        return Evaluation(Hypothesis((u, v), score, phi_W, d_a, reason), too_wide_px=too_wide, tilted=tilted)
    p_C = np.array([fit.centre_m[0], fit.centre_m[1], z_top])
    X_WG, phi_W = pose_from_phi_C(ctx.cell.X_WC, p_C, fit.phi_tool_C_rad, ctx.period_rad)
    tilt = 0.0
    if fit.face_normal_W is not None:
        X_WG = aligned_approach(X_WG, -np.asarray(fit.face_normal_W))
        tilt = tilt_deg(np.asarray(fit.face_normal_W))
        reason = _aligned_tool_reason(ctx, avg, correction, u, v, depth0_m, z_near, X_WG, fit)
        if reason:
            return reject(reason, phi_W, fit.d_a_m)
    pose = _gripper_pose(ctx, X_WG, phi_W, p_C, fit.d_a_m, fit.contact_level_m, fit.to_support, tilt_deg=tilt)
    return Evaluation(Hypothesis((u, v), score, phi_W, float(fit.d_a_m), "", pose), region_features(patch, est, p.grasp, ctx.cell.X_WC))


def _aligned_tool_reason(ctx: GraspContext, avg: AveragedDepth, correction: DepthCorrection, u: float, v: float, depth0_m: float,
                         z_near_m: float, X_WG: np.ndarray, fit: Fit) -> str:
    """Why the tool, leaning along a tilted bore's axis, cannot come down ("" when it can): the tool
    test again in the grasp frame, on a patch as large as its lean, what the camera cannot see
    counted as occupied (tilted.py); the vertical test passed already."""
    cam, g = ctx.cell.camera, ctx.gripper
    X_CG = np.linalg.inv(ctx.cell.X_WC) @ X_WG
    tilt = float(np.degrees(np.arccos(np.clip(X_CG[2, 2], -1.0, 1.0))))
    rows, cols, inside = patch_box(cam, u, v, depth0_m, tilted_reach_m(ctx, tilt) + ctx.params.centre_slack_m, z_near_m,
                                   depth0_m + g.finger_length_m)
    if not inside:
        return "tool footprint leaves the image (along the bore's axis)"
    big = extract_patch(avg, ctx.cell, correction, rows, cols, ctx.fb_px_m, ctx.projector_side)
    pad = 0.75 * float(X_CG[2, 3]) / cam.fx
    descent, hit = tool_descent_along(ctx, big, X_CG, tilt, fit.d_a_m, pad + ctx.clearance_m)
    reason = collision_reason(descent, hit, fit.contact_level_m, g.epsilon_p_m, ctx.params.min_contact_overlap_m, False)
    return f"{reason} (along the bore's axis)" if reason else ""


def _gripper_pose(ctx: GraspContext, X_WG: np.ndarray, phi_W: float, p_C: np.ndarray, d_a_m: float, contact_level_m: float,
                  to_support: bool = False, tilt_deg: float = 0.0) -> GripperPose:
    """The pose of a grasp that passed, its origin at p_C (the grasped surface, camera frame)."""
    uv = ctx.cell.camera.project(p_C)
    return GripperPose(X_WG, float(X_WG[0, 3]), float(X_WG[1, 3]), float(X_WG[2, 3]), phi_W, float(d_a_m), (float(uv[0]), float(uv[1])),
                       float(p_C[2]), ctx.params.grasp.value, float(contact_level_m), to_support, tilt_deg)


def _blocked(reason: str) -> bool:
    """A vertical approach that failed on something in the way (not on the part itself)."""
    return reason.startswith("approach depth") or reason.startswith("jaw tips reach") or "collision" in reason


def tilt_hypothesis(ctx: GraspContext, avg: AveragedDepth, correction: DepthCorrection, patch: LocalPatch, est: OrientationEstimate,
                    u: float, v: float, depth0_m: float, z_near_m: float) -> TiltedFit | None:
    """A tilted grasp (tilted.py) of the part region ``est`` found at the hypothesis, on a patch
    large enough for the tilted tool; None when there is none."""
    cam, p = ctx.cell.camera, ctx.params
    z_top, centre = grasp_surface(patch, est, p.grasp, cam, p.z_window_m, depth0_m)
    if z_top is None:
        return None
    rows, cols, inside = patch_box(cam, u, v, depth0_m, tilted_reach_m(ctx) + p.centre_slack_m, z_near_m,
                                   depth0_m + ctx.gripper.finger_length_m)
    if not inside:  # the tool's reach leaves the image
        return None
    big = extract_patch(avg, ctx.cell, correction, rows, cols, ctx.fb_px_m, ctx.projector_side)
    region = np.zeros(big.shape, dtype=bool)
    rr, cc = np.nonzero(est.region)
    rr, cc = rr + patch.r0 - big.r0, cc + patch.c0 - big.c0
    ok = (rr >= 0) & (rr < big.shape[0]) & (cc >= 0) & (cc < big.shape[1])
    region[rr[ok], cc[ok]] = True
    return fit_tilted(ctx, big, region, centre, z_top, est.phi_C_rad)


def _tilted_evaluation(ctx: GraspContext, u: float, v: float, score: float, tilted: TiltedFit, patch: LocalPatch,
                       est: OrientationEstimate) -> Evaluation:
    X_WG = ctx.cell.X_WC @ tilted.X_CG
    phi_W = wrap_angle(float(np.arctan2(X_WG[1, 0], X_WG[0, 0])), ctx.period_rad)
    pose = _gripper_pose(ctx, X_WG, phi_W, tilted.X_CG[:3, 3], tilted.d_a_m, tilted.contact_level_m,
                         tilt_deg=float(np.rad2deg(tilted.tilt_rad)))
    return Evaluation(Hypothesis((u, v), score, phi_W, tilted.d_a_m, "", pose), region_features(patch, est, ctx.params.grasp, ctx.cell.X_WC))


def _floor_grasp_possible(ctx: GraspContext, patch: LocalPatch, bound_m: float) -> bool:
    """Whether a hypothesis whose d_a bound is at most epsilon_p may still hold a thin part with jaws
    that go down to the floor: the patch sees the floor and the bound allows the thin part's depth."""
    p = ctx.params
    return (ctx.outer and p.support_grasp and bound_m >= p.support_min_depth_m
            and float(patch.height_m[patch.valid].min(initial=np.inf)) <= p.support_height_tol_m)


def orient_and_fit(ctx: GraspContext, patch: LocalPatch, rc: int, cc: int, radius_px: int, rng: np.random.Generator, depth0_m: float,
                   region_depth_m: float, in_bin: np.ndarray | None, above_floor: np.ndarray | None, z_near_m: float
                   ) -> tuple[Fit | None, str, float, float, OrientationEstimate | None, float | None]:
    """Phi from the region reaching region_depth_m below the top, then the jaws, d_a and the tool at
    it and at the angles around it: (the best fit or None, the skeleton angle's reason, its Phi_W, its
    d_a, the orientation estimate, the grasped surface's depth)."""
    cam, p = ctx.cell.camera, ctx.params
    est = estimate_orientation(patch, rc, cc, radius_px, p.grasp, rng, cam.fx, cam.fy, p.ransac_iterations, p.ransac_inlier_px,
                               region_depth_m=region_depth_m, allowed=in_bin, above_floor=above_floor,
                               seed_search_px=int(round(p.region_seed_search_m / (depth0_m / cam.fx))))
    if est is None:
        return None, "no region at the hypothesis", NAN, NAN, None, None
    z_top, centre = grasp_surface(patch, est, p.grasp, cam, p.z_window_m, depth0_m)
    if z_top is None:
        return None, "no valid surface at the hypothesis", NAN, NAN, est, None
    contact = (est.region if ctx.outer else est.solid) & patch.valid
    if not ctx.outer and np.isfinite(p.inner_wall_level_max_m):
        # a wall lower than this passes under jaw tips that stop at the grip depth (a part seen
        # through the hole, the lower of two parts beside a gap): the jaws cannot open against it
        contact &= patch.depth_m <= z_top + p.inner_wall_level_max_m
    pad = 0.75 * z_top / cam.fx  # about half a pixel's diagonal at the grasp depth (m)
    scene = jaw_scene(patch, cam, contact, centre, ctx.r_reach_m, z_near_m, z_top + ctx.d_max_m)
    best, best_q = None, -np.inf
    first_reason, first_phi, first_da = "", NAN, NAN
    q_cap = grasp_quality(np.inf, 0.0, p.grasp, p.quality_cap_m)
    for i, phi in enumerate(closing_angles(est.phi_C_rad, est.ambiguous, ctx.offsets_rad, ctx.period_rad, p.fallback_angles)):
        fit, reason, phi_W, d_a = fit_angle(ctx, scene, patch, centre, z_top, phi, pad, z_near_m)
        if i == 0:
            first_reason, first_phi, first_da = reason, phi_W, d_a
            if fit is None and not est.ambiguous and not (reason.startswith("jaw tips reach") or "collision" in reason):
                # only jaws that could go down but not deep enough, or a tool that hits a
                # neighbour, are turned: across its own axis the region is at its narrowest
                # (wider there: turned jaws would close on a part merged with a neighbour; turning
                # jaws that land on something as high placed 44 parts of 7 piles against 39, but
                # closed on such merged pairs), and a jaw landing on something right beside the
                # part is a neighbour too close to tell apart (the tighter regions are next)
                break
        if fit is None:
            continue
        q = grasp_quality(fit.d_a_m, fit.contact_level_m, p.grasp, p.quality_cap_m)
        if q > best_q:
            best, best_q = fit, q
        # the skeleton's angle is the paper's choice; of the others, stop at the first that holds
        # as well as any could (quality capped); ties keep the angle nearest the skeleton's
        # (without the search: the first valid one, as the paper's fallback for no clear axis)
        if i == 0 or q >= q_cap or p.angle_search_deg <= 0.0:
            break
    if best is not None:
        return best, "", NAN, NAN, est, z_top
    return None, first_reason, first_phi, first_da, est, z_top


def fit_angle(ctx: GraspContext, scene: JawScene, patch: LocalPatch, centre: tuple[float, float], z_top: float, phi: float, pad: float,
              z_near_m: float) -> tuple[Fit | None, str, float, float]:
    """Jaws, d_a, overlap and tool for one closing angle phi (rad, in C): (fit or None, reason,
    Phi_W, d_a)."""
    p, g = ctx.params, ctx.gripper
    jaws = evaluate_jaws(scene, centre, z_top, phi, g, p.grasp, ctx.contact_margin_m, pad, ctx.clearance_m,
                         closed_hole=p.inner_closed_hole and not ctx.outer, roundness_max_m=p.inner_roundness_max_m)
    phi_W = closing_angle_W(ctx.cell.X_WC, phi, ctx.period_rad)
    if jaws.reason:
        return None, jaws.reason, phi_W, NAN
    face_normal_W = None
    if not ctx.outer and np.isfinite(p.inner_surface_tilt_max_deg):
        normal_W = hole_surface_normal_W(scene, jaws.centre_m, z_top, float(np.mean(jaws.contact_radii_m)), ctx.cell.X_WC[:3, :3],
                                         *p.inner_tilt_ring_m, p.inner_tilt_depth_window_m)
        tilt = tilt_deg(normal_W)
        if not tilt <= p.inner_surface_tilt_max_deg:
            return None, f"{TILTED_FACE} ({tilt:.0f} deg)", phi_W, NAN
        if tilt >= p.inner_align_min_deg:
            face_normal_W = tuple(float(c) for c in normal_W)
    d_a, reason = approach_depth(jaws, ctx.d_max_m, g.epsilon_p_m, p.min_contact_overlap_m, ctx.outer)
    # too shallow for the paper's epsilon_p, but the jaws can go down to the floor around a thin part
    d_support = support_depth(jaws, ctx.d_max_m, p.support_min_depth_m, p.support_height_tol_m, p.support_spike_m) if reason and ctx.outer and p.support_grasp else None
    if d_support is not None:
        d_a, reason = d_support, ""
    if reason:
        return None, reason, phi_W, d_a
    if not patch_sees(patch, ctx.cell.camera, jaws.centre_m, ctx.r_reach_m, z_near_m, z_top + d_a):
        return None, "tool footprint leaves the analysed patch", phi_W, d_a
    # the pose X_WG takes (x_G in [-90, 90) deg in W); a tool whose outline is not symmetric may take
    # a symmetric equivalent of the jaws when that side is clear
    phi_tool = canonical_phi_C(ctx.cell.X_WC, phi, ctx.period_rad)
    descent, turn, hit = tool_descent(scene.X_m, scene.Y_m, scene.depth_m, ctx.tool, jaws.centre_m, phi_tool, ctx.tool_turns_rad, z_top, d_a,
                                      pad + ctx.clearance_m)
    to_support = d_support is not None
    min_depth, min_overlap = (p.support_min_depth_m, p.support_min_depth_m) if to_support else (g.epsilon_p_m, p.min_contact_overlap_m)
    reason = collision_reason(descent, hit, jaws.contact_level_m, min_depth, min_overlap, ctx.outer)
    if reason:
        # a tool that leaves the jaws no descent reports the jaws' own d_a, one that leaves too little what it leaves
        return None, reason, phi_W, d_a if descent <= min_depth else descent
    # a tool that stops the descent short of the floor leaves an ordinary grasp (no contact expected)
    return Fit(phi_tool + turn, descent, jaws.centre_m, jaws.contact_level_m, to_support and descent >= d_a, face_normal_W), "", phi_W, descent
