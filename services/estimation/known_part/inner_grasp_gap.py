"""The inner grasp's pose from the centre of mass and the measured jaw gap (an addition to Eq. 6).

An inner grasp leaves the part two DoFs in the plane (Sec. IV-B): its angle about the approach axis
and where the bore sits along the jaws' width (y_G; the jaws centre it along x_G). The paper's
"knowledge of the jaw distance" fixes the second: the jaws open until a jaw corner meets the bore's
wall, so the opening measured by the gripper says how far the bore is off the TCP axis along y_G
(|dy|; with the bore centred the corners at +-w/2 touch, off-centre the far corners touch earlier).
The centre of mass, the best-determined part of the estimate (its direction about z_G settles within
a fraction of a degree in half a second of the transfer, while the principal axes wander by degrees),
then gives the angle: the vector from the bore's centre to the centre of mass is the part's, turned
by the angle. The sign of dy is the one whose angle agrees better with the Eq. 6 hypothesis.

The bore is a circle, or the regular n-gon of the CAD (inradius d/2, its faces' normals at
2 pi k / n in O), which the emulated part is built of.

Pure: arrays in, arrays out.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from binpick.geometry.transforms import make_X, rot_z


def _x_extent(y_rel: np.ndarray, radius_m: float, normal_angles: np.ndarray | None, sign: float) -> np.ndarray:
    """Distance from the bore centre to its wall along sign * x_G at heights y_rel (m) across."""
    y = np.asarray(y_rel, float)
    if normal_angles is None:
        return np.sqrt(np.maximum(radius_m**2 - y**2, 0.0))
    c, s = sign * np.cos(normal_angles), np.sin(normal_angles)
    ok = c > 1e-9
    # the wall along +x': min over faces facing it of (R - y sin)/cos
    return np.min((radius_m - np.outer(y, s[ok])) / c[ok], axis=1)


def jaw_gap_for_offset(dy_m: np.ndarray, yaw_rad: float, bore_radius_m: float, n_sides: int,
                       jaw_thickness_m: float, jaw_width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Jaw gap (inner distance, m) at which two jaws opening along +-x_G touch a bore whose centre is
    ``dy_m`` off the TCP axis along y_G, and the bore centre's resulting x_G offset (m).

    Args:
        dy_m: (N,) offsets along y_G (m).
        yaw_rad: the part's angle about z_G (orients an n-gon bore; unused for a circle).
        bore_radius_m: bore radius (the inradius of an n-gon).
        n_sides: 0 for a circle, else the n-gon's side count.
        jaw_thickness_m, jaw_width_m: jaw size along x_G and y_G.
    """
    dy = np.atleast_1d(np.asarray(dy_m, float))
    normals = None if n_sides <= 0 else yaw_rad + 2.0 * np.pi * np.arange(n_sides) / n_sides
    h = 0.5 * jaw_width_m
    a_plus = np.minimum(_x_extent(-h - dy, bore_radius_m, normals, 1.0), _x_extent(h - dy, bore_radius_m, normals, 1.0))
    a_minus = np.minimum(_x_extent(-h - dy, bore_radius_m, normals, -1.0), _x_extent(h - dy, bore_radius_m, normals, -1.0))
    return a_plus + a_minus - 2.0 * jaw_thickness_m, 0.5 * (a_minus - a_plus)


def bore_offsets_from_gap(gap_m: float, yaw_rad: float, bore_radius_m: float, n_sides: int, jaw_thickness_m: float,
                          jaw_width_m: float, max_offset_m: float = 0.008, step_m: float = 2e-5,
                          tolerance_m: float = 5e-4) -> list[tuple[float, float]]:
    """The bore-centre offsets (dx, dy) in G (m) consistent with the measured gap: one per side of
    the TCP axis (dy >= 0 and dy <= 0; both the same when the gap says centred), each the offset
    whose predicted gap is closest to ``gap_m``; none for a side where no offset comes within
    ``tolerance_m`` of it."""
    out = []
    for sign in (1.0, -1.0):
        dy = sign * np.arange(0.0, max_offset_m + step_m, step_m)
        g, dx = jaw_gap_for_offset(dy, yaw_rad, bore_radius_m, n_sides, jaw_thickness_m, jaw_width_m)
        err = np.abs(g - gap_m)
        # where the gap is flat in dy (centred, n-gon faces) take the offset nearest the centre
        k = int(np.flatnonzero(err <= err.min() + 1e-6)[0])
        if err[k] <= tolerance_m:
            out.append((float(dx[k]), float(dy[k])))
    return out


@lru_cache(maxsize=8)
def smallest_gap_within(offset_m: float, bore_radius_m: float, n_sides: int, jaw_thickness_m: float,
                        jaw_width_m: float) -> float:
    """The smallest jaw gap (m) at which the jaws touch a bore whose centre lies at most ``offset_m``
    off the TCP axis, over every orientation of an n-gon bore: a smaller gap means the bore is
    further off, or not square to the jaws."""
    period = 2.0 * np.pi / n_sides if n_sides > 0 else 1.0
    dy = np.linspace(-offset_m, offset_m, 81)
    return float(min(jaw_gap_for_offset(dy, yaw, bore_radius_m, n_sides, jaw_thickness_m, jaw_width_m)[0].min()
                     for yaw in np.linspace(0.0, period, 17)))


SIDE_MIN_SEPARATION_RAD = np.deg2rad(1.0)  # below this, either side of the axis is as good


def _wrap(a: float) -> float:
    return float(np.angle(np.exp(1j * a)))


def grasp_pose_from_com_and_gap(c_G: np.ndarray, X_GO_hyp: np.ndarray, p_OC: np.ndarray, bore_centre_O: np.ndarray,
                                bore_radius_m: float, n_sides: int, jaw_thickness_m: float, jaw_width_m: float,
                                gap_m: float) -> tuple[np.ndarray, float, bool]:
    """X_GO (4x4) of a flat inner grasp: the bore's axis along z_G (the flip of ``X_GO_hyp`` kept),
    its centre at the offset the jaw gap gives, the angle from the centre of mass ``c_G`` (3,) in G.

    Returns (X_GO, dy_m, decided): ``decided`` is False when the two sides of the axis give angles
    more than ``SIDE_MIN_SEPARATION_RAD`` apart and the hypothesis' angle does not lie clearly
    nearer one of them (outside the middle half between them): estimate on. Falls back to a
    centred bore when the gap fits no offset.
    """
    flip = np.eye(3) if X_GO_hyp[2, 2] >= 0.0 else np.diag([1.0, -1.0, -1.0])
    R_hyp = X_GO_hyp[:3, :3] @ flip.T
    yaw_hyp = float(np.arctan2(R_hyp[1, 0], R_hyp[0, 0]))
    v = flip @ (np.asarray(p_OC, float) - np.asarray(bore_centre_O, float))  # bore centre -> COM, turned by the yaw
    v_angle = float(np.arctan2(v[1], v[0]))

    def yaw_for(dx: float, dy: float) -> float:
        return _wrap(float(np.arctan2(c_G[1] - dy, c_G[0] - dx)) - v_angle)

    yaw0 = yaw_for(0.0, 0.0)
    offsets = bore_offsets_from_gap(gap_m, yaw0, bore_radius_m, n_sides, jaw_thickness_m, jaw_width_m) or [(0.0, 0.0)]
    # the n-gon's orientation depends on the yaw: once more with each candidate's own yaw
    cands = []
    for dx, dy in offsets:
        yaw = yaw_for(dx, dy)
        sols = bore_offsets_from_gap(gap_m, yaw, bore_radius_m, n_sides, jaw_thickness_m, jaw_width_m)
        same_side = [s for s in sols if np.sign(s[1]) == np.sign(dy) or dy == 0.0 or s[1] == 0.0]
        if same_side:
            dx, dy = min(same_side, key=lambda s: abs(s[1] - dy))
            yaw = yaw_for(dx, dy)
        cands.append((abs(_wrap(yaw - yaw_hyp)), yaw, dx, dy))
    cands.sort()
    _, yaw, dx, dy = cands[0]
    decided = True
    if len(cands) == 2:
        sep = abs(_wrap(cands[0][1] - cands[1][1]))
        decided = sep < SIDE_MIN_SEPARATION_RAD or (cands[1][0] - cands[0][0]) > 0.5 * sep
    R = rot_z(yaw) @ flip
    # the bore centre's height: the centre of mass's, less the part's own offset along z
    p_bore_G = np.array([dx, dy, float(c_G[2] - (R @ (np.asarray(p_OC, float) - np.asarray(bore_centre_O, float)))[2])])
    p_GO = p_bore_G - R @ np.asarray(bore_centre_O, float)
    return make_X(R, p_GO), dy, decided
