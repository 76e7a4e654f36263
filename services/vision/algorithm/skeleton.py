"""Topological skeleton of a binary image: Zhang-Suen thinning (1984), vectorised with lookup tables.

Each sub-iteration codes every pixel's 8-neighbourhood as one byte and looks the deletion rule up in
a 256-entry table, so an iteration costs a few array operations on the (small) patch.
"""

from __future__ import annotations

import cv2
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


# weight of each neighbour's bit, laid out as a 3x3 correlation kernel (P9 P2 P3 / P8 . P4 / P7 P6 P5)
_CODE_KERNEL = np.zeros((3, 3), np.float32)
for _bit, (_dr, _dc) in enumerate(_NEIGHBOURS):
    _CODE_KERNEL[1 + _dr, 1 + _dc] = float(1 << _bit)
_LUT1_U8 = _LUT1.astype(np.uint8)
_LUT2_U8 = _LUT2.astype(np.uint8)


def zhang_suen(binary: np.ndarray, max_iterations: int = 100) -> np.ndarray:
    """Skeleton (bool array, same shape) of a boolean image; foreground = True.

    The neighbourhood code of every pixel is one correlation with the bit weights (exact in float32),
    the deletion rule a table lookup; pixels outside the image count as background.
    """
    img = binary.astype(np.uint8)
    for _ in range(max_iterations):
        changed = False
        for lut in (_LUT1_U8, _LUT2_U8):
            code = cv2.filter2D(img.astype(np.float32), -1, _CODE_KERNEL, borderType=cv2.BORDER_CONSTANT).astype(np.uint8)
            delete = cv2.LUT(code, lut) & img
            if delete.any():
                img = img - delete
                changed = True
        if not changed:
            break
    return img.astype(bool)
