"""Hollow between the jaws: an outer grasp whose two jaws close on separate walls.

Two opposed jaws closing across a ring's bore (or across two parts with a gap between them) touch
two separate walls: nothing between the contacts takes the squeeze, the part is held by two line
contacts and rotates or pries out of the jaws in the transfer. Along lines parallel to the closing
direction, between the two jaw contacts, a point is hollow when it lies deeper than a limit (the
caller's: the jaw tips' level, or a set depth below the grasped top if that is shallower); a hollow
stretch counts only when solid points enclose it on both sides (a stretch reaching a contact is the
part's own sloping or ragged edge, not a gap between two walls).

Coordinates are metric in the camera's x-y plane (the approach is along z_C), as in footprint.py.

Invalid pixels (chosen: the patch's filled depth, patch.fill_shadows, not a mask of their own): a
Kinect pixel is invalid mostly because it lies in the projector's shadow of an occluding edge, and
the fill is then the nearest depth it can see (the projector ray grazing the edge); such a pixel is
hollow only when even that bound lies deeper than the limit, i.e. when the shadow's geometry puts
its surface there (a bore's floor seen past its wall's shadow is hollow, as it is). An invalid pixel
with no bound gets the patch's nearest depth and is solid. A dropout that is no shadow (the
emulator drops edge pixels only) gets its projector-side neighbour's bound: at an edge it moves the
edge by its own width, on a flat top it is one enclosed hollow pixel (~1.8 mm at 1 m), far shorter
than any useful limit; it never makes a hollow by itself.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.gripper import GripperGeometry

HOLLOW_REASON = "hollow between the jaws (ring or two parts)"  # a rejected hypothesis' reason starts with it


def longest_enclosed_hollow_m(rho_m: np.ndarray, hollow: np.ndarray) -> float:
    """Longest run of hollow points (sorted by rho_m, metres) with a solid point on both sides, its
    length from midway between its first point and the solid one before it to midway between its
    last point and the solid one after it (m); 0 if there is none."""
    h = np.asarray(hollow, dtype=bool)
    if h.size < 3 or not h.any():
        return 0.0
    edges = np.diff(np.concatenate(([0], h.astype(np.int8), [0])))
    starts = np.nonzero(edges == 1)[0]  # first hollow index of each run
    ends = np.nonzero(edges == -1)[0] - 1  # last hollow index of each run
    enclosed = (starts > 0) & (ends < h.size - 1)
    if not enclosed.any():
        return 0.0
    s, e = starts[enclosed], ends[enclosed]
    lo = 0.5 * (rho_m[s] + rho_m[s - 1])
    hi = 0.5 * (rho_m[e] + rho_m[e + 1])
    return float(np.max(hi - lo))


def hollow_lines_m(
    X_m: np.ndarray,
    Y_m: np.ndarray,
    depth_m: np.ndarray,
    centre_m: tuple[float, float],
    phi_C_rad: float,
    contact_radii_m: tuple[float, ...],
    hollow_below_m: float,
    gripper: GripperGeometry,
    band_m: float,
) -> list[float]:
    """Longest enclosed hollow stretch (m) on each of three lines along the closing direction of two
    opposed jaws: through the centre and at -jaw_width / 4 and +jaw_width / 4 across it (in that
    order). Hollow: deeper than hollow_below_m (camera depth, m). Points within band_m of a line
    (about half a pixel's diagonal) sample it, between jaw 0's contact at +contact_radii_m[0] along
    phi_C_rad + alpha_0 and jaw 1's at -contact_radii_m[1]. [] for a gripper without exactly two
    opposed jaws (no single line between its contacts)."""
    a = gripper.jaw_angles_deg
    if len(a) != 2 or abs(((a[1] - a[0]) % 360.0) - 180.0) > 1e-6:
        return []
    ang = phi_C_rad + np.deg2rad(a[0])
    ca, sa = np.float32(np.cos(ang)), np.float32(np.sin(ang))
    dx = X_m - np.float32(centre_m[0])
    dy = Y_m - np.float32(centre_m[1])
    rho = dx * ca + dy * sa
    tau = dy * ca - dx * sa
    seg = (rho <= np.float32(contact_radii_m[0])) & (rho >= -np.float32(contact_radii_m[1]))
    deep = depth_m > np.float32(hollow_below_m)
    band = np.float32(band_m)
    lengths = []
    for t in (0.0, -gripper.jaw_width_m / 4.0, gripper.jaw_width_m / 4.0):
        sel = seg & (np.abs(tau - np.float32(t)) <= band)
        r = rho[sel]
        order = np.argsort(r, kind="stable")
        lengths.append(longest_enclosed_hollow_m(r[order], deep[sel][order]))
    return lengths


def hollow_between_jaws_m(
    X_m: np.ndarray,
    Y_m: np.ndarray,
    depth_m: np.ndarray,
    centre_m: tuple[float, float],
    phi_C_rad: float,
    contact_radii_m: tuple[float, ...],
    hollow_below_m: float,
    gripper: GripperGeometry,
    band_m: float,
) -> float:
    """Length (m) of the hollow between two opposed jaws' contacts: the median of hollow_lines_m's
    three lines (a majority of the jaw's width sees the gap); 0 without two opposed jaws."""
    lengths = hollow_lines_m(X_m, Y_m, depth_m, centre_m, phi_C_rad, contact_radii_m, hollow_below_m, gripper, band_m)
    return float(np.median(lengths)) if lengths else 0.0
