"""The closing angles tried at a hypothesis: the skeleton's first, then others around it.

A jaw that the skeleton's angle puts on a neighbour may fit turned; a region with no clear axis
(round, square) has no preferred angle, so the whole symmetry period is tried.
"""

from __future__ import annotations

import numpy as np

from services.vision.algorithm.transform import wrap_angle


def angle_offsets(period_rad: float, ambiguous: bool, step_deg: float, search_deg: float, fallback_angles: int) -> tuple[float, ...]:
    """Offsets (rad) of the angle search: 0, +step, -step, +2 step, ... up to +-search_deg (a region
    with no clear axis: the whole period in fallback_angles steps; most such regions are evaluated
    at every depth, so finer steps would cost the most)."""
    step = period_rad / fallback_angles if ambiguous else np.deg2rad(step_deg)
    limit = period_rad / 2.0 if ambiguous else min(np.deg2rad(search_deg), period_rad / 2.0)
    n = int(np.floor(limit / step + 1e-9))
    offsets = [0.0]
    for i in range(1, n + 1):
        for sg in (1.0, -1.0):
            d = sg * i * step
            # +-period/2 are one angle for the jaws: keep one
            if all(abs(wrap_angle(d - b, period_rad)) > 1e-6 for b in offsets):
                offsets.append(d)
    return tuple(offsets)


def closing_angles(phi0_rad: float, ambiguous: bool, offsets_rad: dict[bool, tuple[float, ...]], period_rad: float,
                   fallback_angles: int) -> list[float]:
    """Closing angles (rad, in C) to try, the skeleton's normal phi0 first, then the others nearest
    first. offsets_rad (angle_offsets by ambiguity): the search; {}: the skeleton's angle only, or
    for a region with no clear axis fallback_angles steps over the period (the paper's)."""
    if offsets_rad:
        return [phi0_rad + d for d in offsets_rad[bool(ambiguous)]]
    if ambiguous:
        step = period_rad / fallback_angles
        order = sorted(range(fallback_angles), key=lambda i: min(i, fallback_angles - i))
        return [phi0_rad + i * step for i in order]
    return [phi0_rad]
