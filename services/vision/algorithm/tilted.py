"""The tilted approach (the paper's future work): beside a bin wall, the jaws come down leaning
towards the wall, so the tool above them (housing, IMU, force sensor) leans away from it.

The paper approaches along the camera's viewing direction because then everything the jaws and the
tool sweep has been seen. Off that direction the depth image leaves space unseen: behind every
surface point, along its camera ray, down to the floor. That space counts as occupied here: each
point of the patch stands for a solid column down to the bin floor (the 2.5D reading of a depth
image; a Kinect shadow has its conservative fill depth, see patch.py). The columns, the part's and
everything around it, are expressed in the tilted grasp frame T (z_T the approach, x_T the
closing direction), and the same jaw footprint, approach depth and tool tests as for the
vertical approach run on them there.

Tried only for hypotheses whose vertical approach failed on something in the way (approach depth,
overlap or tool collision) with the part within ``tilt_wall_zone_m`` of a wall; tilts of
``tilt_angles_deg`` towards each wall in the zone (nearest first), closing along the wall, then
along the skeleton's direction; only when no vertical pose passes (pipeline.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.geometry.transforms import apply_X
from services.vision.algorithm.approach_depth import approach_depth
from services.vision.algorithm.cell_model import BinGeometry
from services.vision.algorithm.context import GraspContext
from services.vision.algorithm.footprint import JawScene, evaluate_jaws
from services.vision.algorithm.patch import LocalPatch
from services.vision.algorithm.tool_collision import collision_reason, tool_descent
from services.vision.algorithm.transform import grasp_frame_C


@dataclass(frozen=True)
class TiltedFit:
    """A tilted grasp that passes: its frame in C (z_G the approach, origin on the part's top along
    it), the jaws' descent d_a along z_G, their contact level, the tilt from the vertical (rad)."""

    X_CG: np.ndarray
    d_a_m: float
    contact_level_m: float
    tilt_rad: float


def walls_near(bin_geometry: BinGeometry, p_W: np.ndarray, zone_m: float) -> list[np.ndarray]:
    """Unit vectors (W, horizontal) from p_W towards each bin wall within zone_m of it, nearest first;
    in a corner (two walls in the zone) the diagonal between them comes after them."""
    b = bin_geometry
    walls = [(p_W[0] - b.x_min_m, (-1.0, 0.0)), (b.x_max_m - p_W[0], (1.0, 0.0)),
             (p_W[1] - b.y_min_m, (0.0, -1.0)), (b.y_max_m - p_W[1], (0.0, 1.0))]
    near = sorted((d, n) for d, n in walls if d <= zone_m)
    out = [np.array([n[0], n[1], 0.0]) for _, n in near]
    if len(out) >= 2:
        diag = out[0] + out[1]
        out.append(diag / np.linalg.norm(diag))
    return out


def tilted_frame(a_C: np.ndarray, closing_C: np.ndarray) -> np.ndarray | None:
    """R_CT with z_T = a_C and x_T the closing direction made orthogonal to it (None: parallel)."""
    z = a_C / np.linalg.norm(a_C)
    x = closing_C - float(closing_C @ z) * z
    n = float(np.linalg.norm(x))
    if n < 1e-6:
        return None
    x /= n
    return np.column_stack([x, np.cross(z, x), z])


def solid_columns(points_C: np.ndarray, heights_m: np.ndarray, step_m: float) -> np.ndarray:
    """The points and, behind each along its camera ray, samples every step_m of depth until its
    height above the floor runs out: what the camera cannot see counts as solid. (N, 3) -> (M, 3)."""
    n_steps = np.floor(np.clip(heights_m, 0.0, None) / step_m).astype(int)
    k_max = int(n_steps.max(initial=0))
    out = [points_C]
    for k in range(1, k_max + 1):
        sel = n_steps >= k
        if not sel.any():
            break
        p = points_C[sel]
        out.append(p * ((p[:, 2:3] + np.float32(k * step_m)) / p[:, 2:3]))
    return np.concatenate(out, axis=0)


def solid_scene_C(patch: LocalPatch, centre_C: tuple[float, float], reach_m: float, step_m: float) -> np.ndarray:
    """The patch's points within reach_m (x-y, C) of centre_C as solid columns (:func:`solid_columns`),
    (M, 3) float32 in C."""
    dx, dy = patch.X_m - np.float32(centre_C[0]), patch.Y_m - np.float32(centre_C[1])
    near = dx * dx + dy * dy <= np.float32(reach_m) ** 2
    pts = np.stack([patch.X_m[near], patch.Y_m[near], patch.depth_m[near]], axis=1).astype(np.float32)
    return solid_columns(pts, patch.height_m[near], step_m)


def tilted_reach_m(ctx: GraspContext, tilt_deg: float | None = None) -> float:
    """How far (x-y) from the grasp centre a tool tilted by ``tilt_deg`` (default: the largest of
    ``tilt_angles_deg``) can meet the scene: the vertical reach, and the lean of the tool's prisms
    up to the walls' top (nothing in the bin stands higher)."""
    b = ctx.cell.bin
    wall_h = (b.wall_top_z_m - b.floor_z_m) if b.wall_top_z_m is not None else 0.15
    tilt = max(ctx.params.tilt_angles_deg) if tilt_deg is None else tilt_deg
    return float(ctx.r_reach_m + wall_h * np.tan(np.deg2rad(tilt)))


def tool_descent_along(ctx: GraspContext, patch: LocalPatch, X_CG: np.ndarray, tilt_deg: float, d_a_m: float,
                       pad_m: float) -> tuple[float, str]:
    """The tool test of a pose whose approach z_G leaves the optical axis by ``tilt_deg`` (an inner
    grasp along a tilted bore): the patch's points within reach, as solid columns, in G (origin on
    the grasped surface, x_G the tool's direction). Returns (the jaw tips' descent below the surface
    once the tool is clear, m; the prism that limits it)."""
    p0 = X_CG[:3, 3].astype(np.float32)
    solid_C = solid_scene_C(patch, (p0[0], p0[1]), tilted_reach_m(ctx, tilt_deg), ctx.params.tilt_column_step_m)
    q = (solid_C - p0) @ X_CG[:3, :3].astype(np.float32)
    descent, _, hit = tool_descent(np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1]), np.ascontiguousarray(q[:, 2]),
                                   ctx.tool, (0.0, 0.0), 0.0, (0.0,), 0.0, d_a_m, pad_m)
    return float(descent), hit


def fit_tilted(ctx: GraspContext, patch: LocalPatch, region: np.ndarray, centre_C: tuple[float, float], z_top_C: float,
               phi_skeleton_C: float) -> TiltedFit | None:
    """The first tilted grasp that passes for the part region ``region`` (patch-shaped) whose top lies
    at (centre_C, z_top_C), or None (none passes, or no wall is near). ``patch`` must hold everything
    within :func:`tilted_reach_m` of the centre."""
    cell, p = ctx.cell, ctx.params
    R_WC = cell.X_WC[:3, :3]
    p0_C = np.array([centre_C[0], centre_C[1], z_top_C])
    p0_W = apply_X(cell.X_WC, p0_C)
    normals_W = walls_near(cell.bin, p0_W, p.tilt_wall_zone_m)
    if not normals_W:
        return None
    # the scene within reach of any tilted tool, as solid columns; the jaws close on the part's
    # visible points (a column below its edge leans out of the jaws' reach only where it is seen)
    solid_C = solid_scene_C(patch, (centre_C[0], centre_C[1]), tilted_reach_m(ctx), p.tilt_column_step_m)
    scene_C = tuple(np.ascontiguousarray(a) for a in solid_C.T)
    part = region & patch.valid
    part_C = np.stack([patch.X_m[part], patch.Y_m[part], patch.depth_m[part]], axis=1).astype(np.float32)
    skeleton_W = R_WC @ np.array([np.cos(phi_skeleton_C), np.sin(phi_skeleton_C), 0.0])
    pad = 0.75 * z_top_C / cell.camera.fx
    for n_W in normals_W:
        along_W = np.array([-n_W[1], n_W[0], 0.0])
        closings_W = _distinct([along_W, skeleton_W])
        for tilt_deg in p.tilt_angles_deg:
            t = np.deg2rad(tilt_deg)
            a_W = np.cos(t) * np.array([0.0, 0.0, -1.0]) + np.sin(t) * n_W
            a_C = R_WC.T @ a_W
            for c_W in closings_W:
                R_CT = tilted_frame(a_C, R_WC.T @ _canonical(c_W))
                if R_CT is None:
                    continue
                fit = _fit_in_frame(ctx, R_CT, p0_C, scene_C, part_C, pad, float(t))
                if fit is not None:
                    return fit
    return None


def _canonical(c_W: np.ndarray) -> np.ndarray:
    """The closing direction with its angle about z_W in [-90, 90) deg (the wrist's side, as the
    vertical poses take it)."""
    ang = np.arctan2(c_W[1], c_W[0])
    return -c_W if (ang >= np.pi / 2 or ang < -np.pi / 2) else c_W


def _distinct(directions_W: list[np.ndarray], min_deg: float = 15.0) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for d in directions_W:
        d = d / np.linalg.norm(d)
        if all(abs(float(d @ e)) < np.cos(np.deg2rad(min_deg)) for e in out):
            out.append(d)
    return out


def _fit_in_frame(ctx: GraspContext, R_CT: np.ndarray, p0_C: np.ndarray, scene_C: tuple[np.ndarray, np.ndarray, np.ndarray],
                  part_C: np.ndarray, pad_m: float, tilt_rad: float) -> TiltedFit | None:
    """Jaws, d_a and tool in the tilted frame R_CT (origin p0_C), tilt_rad from the vertical; None when
    they do not pass. scene_C: the scene's points (x, y, z arrays, C); part_C (K, 3): the part's
    visible points."""
    p, g = ctx.params, ctx.gripper
    R = R_CT.astype(np.float32)
    p0 = p0_C.astype(np.float32)
    qc = (part_C - p0) @ R
    z_top = float(qc[:, 2].min())  # the part's first point along the approach
    top = qc[:, 2] <= z_top + p.region_depth_m
    centre = (float(qc[top, 0].mean()), float(qc[top, 1].mean()))
    # only what the jaws or the tool can reach from a centre within the part's extent matters:
    # x_T, y_T of every point first, z_T of those kept
    r = float(np.sqrt(((qc[:, :2] - np.float32(centre)) ** 2).sum(axis=1).max())) + ctx.r_reach_m
    dX, dY, dZ = scene_C[0] - p0[0], scene_C[1] - p0[1], scene_C[2] - p0[2]
    qx = dX * R[0, 0] + dY * R[1, 0] + dZ * R[2, 0] - np.float32(centre[0])
    qy = dX * R[0, 1] + dY * R[1, 1] + dZ * R[2, 1] - np.float32(centre[1])
    keep = qx * qx + qy * qy <= np.float32(r * r)
    qz = dX[keep] * R[0, 2] + dY[keep] * R[1, 2] + dZ[keep] * R[2, 2]
    scene = JawScene(qx[keep] + np.float32(centre[0]), qy[keep] + np.float32(centre[1]), qz, qc[:, 0], qc[:, 1], qc[:, 2])
    jaws = evaluate_jaws(scene, centre, z_top, 0.0, g, p.grasp, ctx.contact_margin_m, pad_m, ctx.clearance_m)
    if jaws.reason:
        return None
    d_a, reason = approach_depth(jaws, ctx.d_max_m, g.epsilon_p_m, p.min_contact_overlap_m, True)
    if reason:
        return None
    descent, turn, hit = tool_descent(scene.X_m, scene.Y_m, scene.depth_m, ctx.tool, jaws.centre_m, 0.0, ctx.tool_turns_rad, z_top,
                                      d_a, pad_m + ctx.clearance_m)
    if collision_reason(descent, hit, jaws.contact_level_m, g.epsilon_p_m, p.min_contact_overlap_m, True):
        return None
    X_CG = np.eye(4)
    X_CG[:3, :3] = R_CT @ grasp_frame_C(turn)  # the tool's turn about z_T
    X_CG[:3, 3] = p0_C + R_CT @ np.array([jaws.centre_m[0], jaws.centre_m[1], z_top])
    return TiltedFit(X_CG, float(descent), float(jaws.contact_level_m), tilt_rad)
