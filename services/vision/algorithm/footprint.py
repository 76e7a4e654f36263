"""Jaw footprints and the approach depth d_a (paper Sec. II-B, Fig. 4).

Coordinates are metric in the camera's x-y plane (the approach is along z_C). Jaw i closes along the
direction at angle phi + alpha_i; rho is the radial and tau the tangential coordinate of a point
relative to the grasp centre for that jaw.

Outer grasp: the jaws come down open and close until they touch the part. The contact radius of jaw
i is the part's farthest point inside the jaw's band (|tau| <= jaw_width / 2); the jaw's footprint
hull over its closing sweep is the band from contact + margin out to the open jaw's outer face
(gap_max / 2 + thickness).
Inner grasp: the jaws come down closed and open until they touch the hole's wall. The wall radius of
jaw i is the nearest part point in its band; the footprint hull over the opening sweep is the band
from gap_min / 2 to wall - margin.

d_a = (smallest depth of any pixel in the jaw footprints) - z_top: how far the jaw tips may descend
below the grasped surface before a jaw touches anything. A clearance margin grows every footprint
on its outer and tangential sides (the arm lands a few millimetres off the commanded pose: its
structure sags and the camera's calibration is not exact), the contact margin on the side facing
the part.

The contact level is how far below z_top the jaws first touch the part: the lowest of the part's
points at the outermost radius of each jaw's band (their median depth, within ``contact_band_m``). Jaw tips that stop
above it close on a flank sloping away below them and squeeze the part out. For a gripper with two opposed jaws the
centre is first moved along the closing direction so both contacts are equally far (the gripper
centres itself on the part, or in the hole, as it closes or opens).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.gripper import GripperGeometry
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.patch import LocalPatch, box_slices


@dataclass(frozen=True)
class JawEvaluation:
    """Result of the jaw footprint test; reason is empty when the jaws fit."""

    centre_m: tuple[float, float]  # (X_C, Y_C) of the (re-centred) grasp centre
    d_jaw_m: float  # descent below z_top before a jaw touches something (m)
    contact_radii_m: tuple[float, ...]
    reason: str
    contact_level_m: float = 0.0  # depth below z_top of the jaws' first contact with the part (m)
    stop_height_m: float = float("nan")  # height above the bin floor of what stops the jaws' descent (m)
    # height above the floor that all but the highest 5% of each footprint's pixels stay under, the
    # larger of the jaws' (m): the level the jaws land on when a few pixels stand out (sensor noise)
    clear_height_m: float = float("nan")


@dataclass(frozen=True)
class JawScene:
    """The patch as flat point arrays, built once per hypothesis and shared by every angle tried."""

    X_m: np.ndarray  # all pixels' points (camera x, y) and their (filled) depth
    Y_m: np.ndarray
    depth_m: np.ndarray
    contact_X_m: np.ndarray  # the points the jaws close on (part) or open against (hole wall)
    contact_Y_m: np.ndarray
    contact_depth_m: np.ndarray | None = None  # their depth (m); None: contact level 0
    height_m: np.ndarray | None = None  # all pixels' height above the bin floor (m); None: not known

    @classmethod
    def from_patch(cls, patch: LocalPatch, contact_mask: np.ndarray) -> "JawScene":
        return cls(patch.X_m.ravel(), patch.Y_m.ravel(), patch.depth_m.ravel(), patch.X_m[contact_mask], patch.Y_m[contact_mask],
                   patch.depth_m[contact_mask], patch.height_m.ravel())

    def near(self, centre_m: tuple[float, float], radius_m: float) -> "JawScene":
        """The scene's points within radius_m (x-y) of centre_m only (the contact points all kept)."""
        dx = self.X_m - np.float32(centre_m[0])
        dy = self.Y_m - np.float32(centre_m[1])
        keep = dx * dx + dy * dy <= np.float32(radius_m) ** 2
        return JawScene(self.X_m[keep], self.Y_m[keep], self.depth_m[keep], self.contact_X_m, self.contact_Y_m, self.contact_depth_m,
                        None if self.height_m is None else self.height_m[keep])


def jaw_scene(patch: LocalPatch, camera, contact: np.ndarray, centre_m: tuple[float, float], r_reach_m: float, z_near_m: float,
              z_far_m: float) -> JawScene:
    """The patch's points that any footprint of any angle can reach, as a JawScene; contact (patch-
    shaped bool): the points the jaws close on or open against.

    Every footprint lies within r_reach_m of a grasp centre that self-centring keeps inside the
    contact region's extent (r_reg around centre_m): only the pixels seeing that disc, between
    z_near_m and z_far_m, count (the pixel box first, then the disc)."""
    cX, cY, cD = patch.X_m[contact], patch.Y_m[contact], patch.depth_m[contact]
    if not len(cX):
        return JawScene.from_patch(patch, contact)
    r_reg = float(np.sqrt(np.max((cX - np.float32(centre_m[0])) ** 2 + (cY - np.float32(centre_m[1])) ** 2)))
    R = r_reg + r_reach_m
    sl = box_slices(patch, camera, centre_m, R, z_near_m, z_far_m)
    scene = JawScene(patch.X_m[sl].ravel(), patch.Y_m[sl].ravel(), patch.depth_m[sl].ravel(), cX, cY, cD, patch.height_m[sl].ravel())
    return scene.near(centre_m, R)


def _rho_tau(dx: np.ndarray, dy: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    ca, sa = np.float32(np.cos(angle)), np.float32(np.sin(angle))
    return dx * ca + dy * sa, dy * ca - dx * sa


def _median(a: np.ndarray) -> float:
    """np.median of a non-empty array by selection (the same value, without np.median's overhead)."""
    n = a.size
    k = n // 2
    if n % 2:
        return float(np.partition(a, k)[k])
    p = np.partition(a, [k - 1, k])
    return float((p[k - 1] + p[k]) / a.dtype.type(2))


def _jaw_frames(dx: np.ndarray, dy: np.ndarray, phi: float, jaw_angles_deg: tuple[float, ...]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(rho, |tau|) of the points for each jaw; a jaw opposite an earlier one reuses its frame
    (rho -> -rho, |tau| alike)."""
    out, done = [], []
    for a_deg in jaw_angles_deg:
        twin = next((k for k, b in enumerate(done) if abs(((a_deg - b) % 360.0) - 180.0) < 1e-9), None)
        if twin is not None:
            out.append((-out[twin][0], out[twin][1]))
        else:
            rho, tau = _rho_tau(dx, dy, phi + np.deg2rad(a_deg))
            out.append((rho, np.abs(tau)))
        done.append(a_deg)
    return out


def _opposed_pair(gripper: GripperGeometry) -> bool:
    a = gripper.jaw_angles_deg
    return len(a) == 2 and abs(((a[1] - a[0]) % 360.0) - 180.0) < 1e-6


def _contacts(scene: JawScene, centre, phi: float, gripper: GripperGeometry, grasp: GraspType,
              band_m: float = 0.002) -> tuple[list[float], list[float]]:
    """Per jaw contact radius (outer: farthest part point; inner: nearest wall point), NaN if none,
    and the median depth (m, camera z) of the contact points within band_m of it (NaN if unknown;
    the median: the part's edge pixels mix its depth with the floor's)."""
    half_w = np.float32(gripper.jaw_width_m / 2.0)
    dx = scene.contact_X_m - np.float32(centre[0])
    dy = scene.contact_Y_m - np.float32(centre[1])
    radii, depths = [], []
    frames = _jaw_frames(dx, dy, phi, gripper.jaw_angles_deg)
    for rho, abs_tau in frames:
        sel = (abs_tau <= half_w) & (rho > 0)
        if not sel.any():
            radii.append(np.nan)
            depths.append(np.nan)
            continue
        r = float(rho[sel].max() if grasp is GraspType.OUTER else rho[sel].min())
        radii.append(r)
        if scene.contact_depth_m is None:
            depths.append(np.nan)
        else:
            near = sel & (np.abs(rho - np.float32(r)) <= np.float32(band_m))
            depths.append(_median(scene.contact_depth_m[near]))
    return radii, depths


def _hole_middle(scene: JawScene, centre: tuple[float, float], phi: float, gripper: GripperGeometry, grasp: GraspType,
                 band_m: float, rounds: int = 3) -> tuple[tuple[float, float], float]:
    """The hole's middle, the centre moved to the middle of its chords along phi and across it in
    turn, and how much wider the hole is one way than the other there (m; a chord through a point
    15 mm off a 46 mm bore's centre is 11 mm short of its diameter); inf when a wall is missing."""
    x, y = centre
    for _ in range(rounds):
        widths = []
        for a in (phi, phi + 0.5 * np.pi):
            r, _ = _contacts(scene, (x, y), a, gripper, grasp, band_m)
            if any(np.isnan(v) for v in r):
                return (x, y), np.inf
            shift = 0.5 * (r[0] - r[1])
            x, y = x + shift * np.cos(a), y + shift * np.sin(a)
            widths.append(r[0] + r[1])
    return (x, y), abs(widths[0] - widths[1])


def evaluate_jaws(
    scene: JawScene,
    centre_m: tuple[float, float],
    z_top_m: float,
    phi_C_rad: float,
    gripper: GripperGeometry,
    grasp: GraspType,
    margin_m: float,
    pad_m: float = 0.0,
    clearance_m: float = 0.0,
    contact_band_m: float = 0.002,
    closed_hole: bool = False,
    roundness_max_m: float = np.inf,
) -> JawEvaluation:
    """Jaw contacts, self-centring, footprints and d_jaw for a grasp at centre_m with closing angle phi.

    pad_m widens each footprint sideways and outwards (pixel centres sample the scene; an obstacle
    can reach into a footprint by up to half a pixel without any of its pixel centres inside).
    clearance_m widens it further on the same sides (positioning error of the arm); margin_m is the
    gap kept between a jaw and the part it closes on (outer) or the wall it opens against (inner).
    closed_hole (inner, two opposed jaws): the hole must have a wall within the open jaws' reach at
    right angles to the closing direction on both sides too, and its widths along and across the
    closing direction, through its middle, may differ by at most roundness_max_m (a round
    hole seen end-on: a bore tilted away from the camera's axis looks narrower along its tilt, and a
    gap between parts is seldom as wide one way as the other); the jaws are then centred on that
    middle.
    """
    t = gripper.jaw_thickness_m
    centre = (float(centre_m[0]), float(centre_m[1]))
    radii, contact_depths = _contacts(scene, centre, phi_C_rad, gripper, grasp, contact_band_m)
    if grasp is GraspType.OUTER:
        radii = [0.0 if np.isnan(r) else r for r in radii]
    elif any(np.isnan(r) for r in radii):
        return JawEvaluation(centre, 0.0, tuple(radii), "no hole wall along a jaw")
    elif closed_hole and _opposed_pair(gripper):
        across, _ = _contacts(scene, centre, phi_C_rad + 0.5 * np.pi, gripper, grasp, contact_band_m)
        if any(np.isnan(r) or r > gripper.gap_max_m / 2.0 + t for r in across):
            return JawEvaluation(centre, 0.0, tuple(radii), "hole open across the jaws")
        middle, out_of_round = _hole_middle(scene, centre, phi_C_rad, gripper, grasp, contact_band_m)
        if out_of_round > roundness_max_m:
            return JawEvaluation(centre, 0.0, tuple(radii), f"hole not round ({out_of_round * 1000:.0f} mm wider one way)")
        # the jaws go down in the hole's middle: across the closing direction nothing centres them
        # (the hole region's centroid lay 5-10 mm off the bores of rods in a pile, and the jaws hit the rim)
        centre = middle
        radii, contact_depths = _contacts(scene, centre, phi_C_rad, gripper, grasp, contact_band_m)
    if _opposed_pair(gripper):
        delta = 0.5 * (radii[0] - radii[1])
        centre = (centre[0] + delta * np.cos(phi_C_rad), centre[1] + delta * np.sin(phi_C_rad))
        radii = [radii[0] - delta, radii[1] + delta]
    r_open_out = gripper.gap_max_m / 2.0 + t
    level = [d - z_top_m for d in contact_depths if not np.isnan(d)]
    contact_level = max(max(level), 0.0) if level else 0.0
    spans = []
    for r_c in radii:
        if grasp is GraspType.OUTER:
            if r_c + margin_m > gripper.gap_max_m / 2.0:
                return JawEvaluation(centre, 0.0, tuple(radii), "part wider than the open jaws")
            spans.append((max(r_c + margin_m, gripper.gap_min_m / 2.0), r_open_out + pad_m + clearance_m))
        else:
            if r_c < gripper.gap_min_m / 2.0 + t + margin_m:
                return JawEvaluation(centre, 0.0, tuple(radii), "hole narrower than the closed jaws")
            if r_c - t > gripper.gap_max_m / 2.0:
                return JawEvaluation(centre, 0.0, tuple(radii), "hole wider than the open jaws")
            spans.append((gripper.gap_min_m / 2.0, r_c - margin_m))
    # only pixels within reach of a jaw matter
    dx = scene.X_m - np.float32(centre[0])
    dy = scene.Y_m - np.float32(centre[1])
    grow = pad_m + clearance_m
    reach = np.float32(np.hypot(r_open_out + grow, gripper.jaw_width_m / 2.0 + grow))
    near = (dx * dx + dy * dy) <= reach * reach
    dx, dy, depth = dx[near], dy[near], scene.depth_m[near]
    height = None if scene.height_m is None else scene.height_m[near]
    half_w = np.float32(gripper.jaw_width_m / 2.0 + grow)
    d_jaw, stop_height, clear_height = np.inf, np.nan, -np.inf
    for (lo, hi), (rho, abs_tau) in zip(spans, _jaw_frames(dx, dy, phi_C_rad, gripper.jaw_angles_deg)):
        fp = (abs_tau <= half_w) & (rho >= np.float32(lo)) & (rho <= np.float32(hi))
        if not fp.any():
            return JawEvaluation(centre, 0.0, tuple(radii), "jaw footprint has no pixels")
        k = int(np.argmin(np.where(fp, depth, np.inf)))
        if float(depth[k]) - z_top_m < d_jaw:
            d_jaw = float(depth[k]) - z_top_m
            stop_height = np.nan if height is None else float(height[k])
        if height is not None:
            h_fp = height[fp]
            q = min(int(0.95 * h_fp.size), h_fp.size - 1)
            clear_height = max(clear_height, float(np.partition(h_fp, q)[q]))
    return JawEvaluation(centre, float(d_jaw), tuple(radii), "", float(contact_level), float(stop_height),
                         float(clear_height) if height is not None else np.nan)
