"""Grasp hypotheses: local maxima (outer grasps) or minima (inner grasps) of C, best first.

Each hypothesis handed out suppresses the local area around it (a disc of suppress_radius_px), so the
next one is a different place (Algorithm 1's "delete local area in C").
"""

from __future__ import annotations

import cv2
import numpy as np


class PeakQueue:
    """Iterates the strict 3x3 local extrema of sign * C inside a mask, best first, with suppression."""

    def __init__(self, C: np.ndarray, mask: np.ndarray, sign: float, min_score: float, suppress_radius_px: float):
        S = (C * np.float32(sign)).astype(np.float32)
        S_masked = np.where(mask, S, np.float32(-np.inf))
        local_max = (S_masked >= cv2.dilate(S_masked, np.ones((3, 3), np.uint8))) & mask & (S_masked >= min_score)
        rows, cols = np.nonzero(local_max)
        scores = S[rows, cols]
        order = np.lexsort((cols, rows, -scores))  # best first; ties by position, deterministic
        self._rows, self._cols, self._scores = rows[order], cols[order], scores[order]
        self._S = S
        self._i = 0
        self._taken: list[tuple[float, float]] = []
        self._r2 = float(suppress_radius_px) ** 2

    @property
    def n_candidates(self) -> int:
        return len(self._rows)

    def __iter__(self):
        return self

    def __next__(self) -> tuple[float, float, float]:
        """(row, col, score) with subpixel row/col (search resolution); score = sign * C."""
        while self._i < len(self._rows):
            r, c, s = int(self._rows[self._i]), int(self._cols[self._i]), float(self._scores[self._i])
            self._i += 1
            if any((r - tr) ** 2 + (c - tc) ** 2 <= self._r2 for tr, tc in self._taken):
                continue
            self._taken.append((r, c))
            dr, dc = _subpixel(self._S, r, c)
            return r + dr, c + dc, s
        raise StopIteration


def _subpixel(S: np.ndarray, r: int, c: int) -> tuple[float, float]:
    """Offsets in [-0.5, 0.5] of a parabola through the peak and its neighbours, per axis."""
    h, w = S.shape

    def vertex(a: float, b: float, cc: float) -> float:
        den = a - 2.0 * b + cc
        if not np.isfinite(den) or den >= 0.0:
            return 0.0
        return float(np.clip(0.5 * (a - cc) / den, -0.5, 0.5))

    dr = vertex(S[r - 1, c], S[r, c], S[r + 1, c]) if 0 < r < h - 1 else 0.0
    dc = vertex(S[r, c - 1], S[r, c], S[r, c + 1]) if 0 < c < w - 1 else 0.0
    return dr, dc
