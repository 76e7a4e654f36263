"""The rotationally symmetric gripper kernel K_G (paper Sec. II-B, Fig. 3(a)).

K_G is the gripper's footprint averaged over all rotations about the approach axis, so one
correlation tests every orientation at once. Two regions, each normalised to unit weight so the
correlation C = (mean height where the part must be) - (mean height where the jaws must go), in m:

- outer grasp: centre disc r <= gap_max / 2 (between the open jaws: the part) is +, weighted by
  1 - r / r_centre so the part is wanted in the middle; the annulus the
  open jaws sweep when rotated is -, weighted by the fraction of angles a jaw covers at radius r;
  high regions with low surroundings give maxima;
- inner grasp: the disc the closed jaws cover when rotated is + (the hole: must be low, same weighting); the annulus
  the jaws sweep while opening is - (the hole's wall); holes give minima.

The kernel is built in metres and sampled at the pixel pitch s (m/px): K'_G = K_G scaled by s.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from binpick.cell.gripper import GripperGeometry


class GraspType(str, Enum):
    OUTER = "outer"  # jaws close on the part from outside
    INNER = "inner"  # jaws open inside a hole


def jaw_coverage(r_m: np.ndarray, r_in_m: float, r_out_m: float, width_m: float, n_jaws: int, n_angles: int = 360) -> np.ndarray:
    """Fraction of rotation angles for which one of n_jaws rectangles covers a point at radius r_m.

    A jaw rectangle spans [r_in_m, r_out_m] radially and +-width_m/2 tangentially; jaws are assumed
    not to overlap in angle (true for gripper jaws), so fractions add.
    """
    theta = (np.arange(n_angles) + 0.5) * (2.0 * np.pi / n_angles)
    r = np.asarray(r_m, dtype=float)[..., None]
    x = r * np.cos(theta)
    y = r * np.sin(theta)
    inside = (x >= r_in_m) & (x <= r_out_m) & (np.abs(y) <= width_m / 2.0)
    return np.minimum(1.0, n_jaws * inside.mean(axis=-1))


def kernel_radii_m(gripper: GripperGeometry, grasp: GraspType) -> tuple[float, float]:
    """(centre radius, outer radius) of the kernel in metres."""
    t, w = gripper.jaw_thickness_m, gripper.jaw_width_m
    r_out = float(np.hypot(gripper.gap_max_m / 2.0 + t, w / 2.0))
    if grasp is GraspType.OUTER:
        return gripper.gap_max_m / 2.0, r_out
    return float(np.hypot(gripper.gap_min_m / 2.0 + t, w / 2.0)), r_out


def radial_profile(gripper: GripperGeometry, grasp: GraspType, r_m: np.ndarray) -> np.ndarray:
    """Unnormalised kernel value at radius r_m: +1 in the centre region, -coverage in the jaw annulus."""
    r = np.asarray(r_m, dtype=float)
    t, w, n = gripper.jaw_thickness_m, gripper.jaw_width_m, gripper.n_jaws
    r_c, r_out = kernel_radii_m(gripper, grasp)
    if grasp is GraspType.OUTER:
        neg = jaw_coverage(r, gripper.gap_max_m / 2.0, gripper.gap_max_m / 2.0 + t, w, n)
    else:  # the opening sweep, from closed to open
        neg = jaw_coverage(r, gripper.gap_min_m / 2.0, gripper.gap_max_m / 2.0 + t, w, n)
    # the centre's weight falls off linearly towards the jaws: a part smaller than the centre region
    # then gives a peak at its own centre instead of a plateau as wide as the slack between the jaws
    pos = np.clip(1.0 - r / r_c, 0.0, None) * (r <= r_c)
    neg = np.where(r > r_c, neg, 0.0) * (r <= r_out)
    return pos - neg


def build_kernel(gripper: GripperGeometry, grasp: GraspType, pixel_m: float, supersample: int = 4) -> np.ndarray:
    """K'_G sampled at pixel pitch pixel_m (m/px): (2k+1, 2k+1) float32, + part sums to 1, - part to -1.

    Each pixel's value is the mean of supersample^2 samples of the radial profile, so the kernel
    stays smooth when the pixel pitch is coarse (search at reduced resolution).
    """
    _, r_out = kernel_radii_m(gripper, grasp)
    k = int(np.ceil(r_out / pixel_m))
    offs = (np.arange(supersample) + 0.5) / supersample - 0.5
    c = np.arange(-k, k + 1, dtype=float)
    xs = (c[:, None] + offs[None, :]).ravel() * pixel_m
    r = np.hypot(xs[:, None], xs[None, :])
    r_unique, inv = np.unique(np.round(r, 7), return_inverse=True)
    prof = radial_profile(gripper, grasp, r_unique)[inv].reshape(r.shape)
    n = 2 * k + 1
    prof = prof.reshape(n, supersample, n, supersample).mean(axis=(1, 3))
    pos = np.clip(prof, 0.0, None)
    neg = np.clip(-prof, 0.0, None)
    kern = pos / pos.sum() - neg / neg.sum()
    return kern.astype(np.float32)


class KernelCache:
    """Kernels keyed by the pixel pitch rounded to 1 % steps (rebuilt only when the scale changes)."""

    def __init__(self, gripper: GripperGeometry, grasp: GraspType):
        self.gripper = gripper
        self.grasp = grasp
        self._cache: dict[int, tuple[float, np.ndarray]] = {}

    def get(self, pixel_m: float) -> tuple[float, np.ndarray]:
        """(pitch actually used in m/px, kernel) for a requested pixel pitch in m/px."""
        key = int(np.round(np.log(pixel_m) / 0.01))
        if key not in self._cache:
            pitch = float(np.exp(key * 0.01))
            self._cache[key] = (pitch, build_kernel(self.gripper, self.grasp, pitch))
        return self._cache[key]
