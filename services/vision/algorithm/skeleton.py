"""Topological skeleton of a binary image: Zhang-Suen thinning (1984), vectorised with lookup tables.

Each sub-iteration codes every pixel's 8-neighbourhood as one byte and looks the deletion rule up in
a 256-entry table, so an iteration costs a few array operations on the (small) patch.
"""

from __future__ import annotations

import numpy as np

# neighbour order P2..P9: N, NE, E, SE, S, SW, W, NW as (drow, dcol)
_NEIGHBOURS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


def _build_luts() -> tuple[np.ndarray, np.ndarray]:
    codes = np.arange(256)
    p = ((codes[:, None] >> np.arange(8)[None, :]) & 1).astype(int)  # p[:, 0] = P2 ... p[:, 7] = P9
    b = p.sum(axis=1)
    a = ((p == 0) & (np.roll(p, -1, axis=1) == 1)).sum(axis=1)  # 0 -> 1 transitions P2..P9, P2
    p2, p4, p6, p8 = p[:, 0], p[:, 2], p[:, 4], p[:, 6]
    base = (b >= 2) & (b <= 6) & (a == 1)
    lut1 = base & (p2 * p4 * p6 == 0) & (p4 * p6 * p8 == 0)
    lut2 = base & (p2 * p4 * p8 == 0) & (p2 * p6 * p8 == 0)
    return lut1, lut2


_LUT1, _LUT2 = _build_luts()


def zhang_suen(binary: np.ndarray, max_iterations: int = 100) -> np.ndarray:
    """Skeleton (bool array, same shape) of a boolean image; foreground = True."""
    img = np.zeros((binary.shape[0] + 2, binary.shape[1] + 2), dtype=np.uint8)
    img[1:-1, 1:-1] = binary.astype(np.uint8)
    h, w = binary.shape
    for _ in range(max_iterations):
        changed = False
        for lut in (_LUT1, _LUT2):
            code = np.zeros((h, w), dtype=np.uint8)
            for bit, (dr, dc) in enumerate(_NEIGHBOURS):
                code |= img[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] << bit
            centre = img[1:-1, 1:-1]
            delete = lut[code] & (centre == 1)
            if delete.any():
                centre[delete] = 0
                changed = True
        if not changed:
            break
    return img[1:-1, 1:-1].astype(bool)
