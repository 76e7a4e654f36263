"""Fast order statistics on small arrays (np.percentile's overhead is ~10x a partition)."""

from __future__ import annotations

import numpy as np


def quantile(x: np.ndarray, q: float) -> float:
    """The q-quantile (0..1) of x by selection (nearest rank, lower), NaN for an empty array."""
    a = np.asarray(x).ravel()
    if a.size == 0:
        return float("nan")
    k = int(np.clip(round(q * (a.size - 1)), 0, a.size - 1))
    return float(np.partition(a, k)[k])


def median(x: np.ndarray) -> float:
    """Median of x (lower median for even sizes), NaN for an empty array."""
    return quantile(x, 0.5)
