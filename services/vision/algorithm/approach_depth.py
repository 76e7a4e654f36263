"""The approach depth d_a of the jaws (paper Sec. II-B): how far their tips may descend below the
grasped surface, and whether that is deep enough to hold the part."""

from __future__ import annotations

from services.vision.algorithm.footprint import JawEvaluation
from services.vision.algorithm.patch import LocalPatch


def approach_depth_bound_m(patch: LocalPatch, rc: int, cc: int, radius_px: int) -> float | None:
    """An upper bound of d_a (m) at patch pixel (rc, cc), before any orientation: every footprint lies
    in the patch and the grasped surface is no higher than the highest point within radius_px of the
    hypothesis, so d_a <= (deepest point of the patch) - (highest point near it). None: no valid
    point near it."""
    rows = slice(max(rc - radius_px, 0), rc + radius_px + 1)
    cols = slice(max(cc - radius_px, 0), cc + radius_px + 1)
    win, win_valid = patch.depth_m[rows, cols], patch.valid[rows, cols]
    if not win_valid.any():
        return None
    return float(patch.depth_m.max()) - float(win[win_valid].min())


def approach_depth(jaws: JawEvaluation, d_max_m: float, epsilon_p_m: float, min_overlap_m: float, outer: bool) -> tuple[float, str]:
    """(d_a in m, reason): the jaws' descent capped at d_max_m; reason "" when it passes: deeper than
    epsilon_p and, for outer grasps, at least min_overlap_m below the jaws' contact level on the part
    (jaws closing above the part's widest level squeeze it out)."""
    d_a = min(jaws.d_jaw_m, d_max_m)
    if d_a <= epsilon_p_m:
        return d_a, f"approach depth {d_a * 1000:.1f} mm <= epsilon_p"
    if outer and d_a - jaws.contact_level_m < min_overlap_m:
        return d_a, f"jaw tips reach {(d_a - jaws.contact_level_m) * 1000:.1f} mm below the contact level < min overlap"
    return d_a, ""


def bound_reason(d_a_bound_m: float) -> str:
    """The reason a hypothesis whose bound already fails is refused with (no orientation needed)."""
    return f"approach depth <= {d_a_bound_m * 1000:.1f} mm <= epsilon_p (bound)"


def support_depth(jaws: JawEvaluation, d_max_m: float, min_depth_m: float, height_tol_m: float, spike_m: float) -> float | None:
    """d_a (m) of a grasp whose jaws go down to the bin floor (thin parts), or None: the footprints
    are clear down to it but for a few pixels of sensor noise (the level all but 5% of them stay
    under is at most height_tol_m above the floor, the highest at most spike_m more), and both that
    descent and the jaws' reach below the contact level are at least min_depth_m. d_a is the descent
    to that level (the top's height above the floor, less the level)."""
    # a few pixels may stand out by the sensor's noise, not by a part's or a wall's height
    if not (jaws.clear_height_m <= height_tol_m and jaws.stop_height_m <= height_tol_m + spike_m):  # NaN: heights not known
        return None
    top_height_m = jaws.stop_height_m + jaws.d_jaw_m
    d_a = min(top_height_m - max(jaws.clear_height_m, 0.0), d_max_m)
    if d_a < min_depth_m or d_a - jaws.contact_level_m < min_depth_m:
        return None
    return d_a
