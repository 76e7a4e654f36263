"""Kinect v1 depth noise model: true depth (m, float) -> driver-style depth (uint16 mm, 0 = invalid).

The Kinect v1 measures disparity against a stored IR speckle pattern; depth z = f b / d with
baseline b = 7.5 cm and 1/8 px disparity resolution. What this model does, per frame:

0. depth scale: the true depth times ``depth_scale`` (what is left of the device's own baseline and
   focal calibration, a fraction of a percent);
1. lateral jitter: pixels in the band around depth edges take the depth of a random neighbour
   (in flat regions a 1 px shift changes nothing, so only the band is touched, which keeps it fast);
   and flying pixels: a share ``flying_pixel_prob`` of the edge pixels that have a surface on both
   sides read a depth between the near and the far one (the correlation window straddles the edge);
2. projector shadows: the IR projector sits ``projector_offset_x_m`` along x_C; a surface point the
   projector cannot see (another surface hides it along the projector's ray) gets no depth. Along a
   row (the epipolar line) the projector column is u_P = u - f b / z; with the projector on +x_C a
   pixel is shadowed when some pixel to its right has a smaller u_P (a running minimum per row over
   the few columns that can matter, computed as one erosion);
3. disparity noise and quantisation: d = f b / z + drift + N(0, sigma_d^2), rounded to 1/8 px
   (the white noise comes from a seeded bank read at a random offset per frame, for speed).
   sigma_d is set so the total axial standard deviation (noise and quantisation together) is
   ``axial_sigma_ref_m`` at ``z_ref_m``; in depth it grows with z^2 (Khoshelham & Elberink 2012).
   The noise is spatially correlated: disparity comes from matching a window of the speckle
   pattern, so neighbouring pixels share their error; a share ``correlated_share`` of its variance
   is white noise smoothed over ``correlation_px`` (Gaussian sigma), the rest is per pixel (Nguyen
   et al. 2012 model the axial and lateral noise; the correlation length is the matching window's);
4. slow thermal drift: a disparity offset and a small tilt across the image that settle with time
   constant ``drift_tau_s`` after power-up, plus a slow oscillation; amplitudes and phase from the
   seed; a deterministic function of stamp_ns (affine in disparity, so a depth error of a few mm);
5. invalid pixels: out of range (< min_range_m or > max_range_m), shadows, and a random dropout of
   pixels on depth edges.

Determinism: the drift parameters come from the seed; each frame's noise from (seed, stamp_ns), so
the output depends only on the seed and the frame's own inputs, not on the order of calls.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.geometry.camera import PinholeCamera


@dataclass(frozen=True)
class KinectNoiseParams:
    """Parameters of the Kinect v1 depth model (metres, pixels, seconds)."""

    baseline_m: float = 0.075
    subpixel: float = 1.0 / 8.0  # disparity quantisation step (px)
    axial_sigma_ref_m: float = 0.002  # total 1-sigma axial noise at z_ref_m
    z_ref_m: float = 1.09
    projector_offset_x_m: float = 0.075  # projector position along x_C
    lateral_sigma_px: float = 0.6  # std of the per-pixel lateral shift near edges
    edge_threshold_m: float = 0.01  # neighbour depth step that makes a pixel an edge pixel
    edge_dropout_prob: float = 0.25  # chance that an edge pixel is invalid
    min_range_m: float = 0.4
    max_range_m: float = 4.0
    drift_offset_max_m: float = 0.005  # settled drift at z_ref_m: |offset| up to this (m)
    drift_tilt_max_m: float = 0.0015  # settled drift difference edge-to-centre of the image (m)
    drift_tau_s: float = 300.0  # warm-up time constant (s)
    drift_wobble_m: float = 0.0005  # amplitude of the slow oscillation at z_ref_m (m)
    drift_wobble_period_s: float = 240.0
    depth_scale: float = 1.0  # measured / true depth before noise
    correlated_share: float = 0.5  # share of the disparity noise variance that is spatially correlated
    correlation_px: float = 2.0  # Gaussian sigma (px) of the correlated share (a 9x9 matching window)
    flying_pixel_prob: float = 0.15  # chance that an edge pixel between two surfaces reads a depth in between


class KinectDepthModel:
    """Seeded Kinect v1 depth model for one camera."""

    def __init__(self, camera: PinholeCamera, seed: int, params: KinectNoiseParams = KinectNoiseParams()):
        self.camera = camera
        self.seed = int(seed)
        self.params = params
        p = params
        self._fb = camera.fx * p.baseline_m  # px * m
        # disparity change (px) that moves depth by dz at z_ref: dd = dz * f b / z^2
        px_per_m_ref = self._fb / p.z_ref_m**2
        q_var = p.subpixel**2 / 12.0
        sigma_total_d = p.axial_sigma_ref_m * px_per_m_ref
        self.sigma_d_px = float(np.sqrt(max(sigma_total_d**2 - q_var, 0.0)))
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x4B1]))
        self._drift_offset_px = float(rng.uniform(0.5, 1.0) * rng.choice([-1.0, 1.0]) * p.drift_offset_max_m * px_per_m_ref)
        tilt_dir = rng.uniform(0.0, 2.0 * np.pi)
        tilt = rng.uniform(0.3, 1.0) * p.drift_tilt_max_m * px_per_m_ref
        self._drift_tilt_px = (float(tilt * np.cos(tilt_dir)), float(tilt * np.sin(tilt_dir)))
        self._wobble_px = float(p.drift_wobble_m * px_per_m_ref)
        self._wobble_phase = float(rng.uniform(0.0, 2.0 * np.pi))
        h, w = camera.height, camera.width
        # normalised image coordinates in [-1, 1] for the drift tilt
        self._un = ((np.arange(w, dtype=np.float32) - camera.cx) / (w / 2.0))[None, :]
        self._vn = ((np.arange(h, dtype=np.float32) - camera.cy) / (h / 2.0))[:, None]
        self._cols = np.arange(w, dtype=np.float32)[None, :]
        self._lut = self._depth_table()
        # White noise bank (2H x 2W, unit variance, scaled by sigma_d); each frame reads a window at a
        # seeded random offset with a random sign: drawing 300k normals per frame would cost ~3 ms.
        bank_rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0xBA4C]))
        bank = bank_rng.standard_normal(size=(2 * h, 2 * w), dtype=np.float32)
        if p.correlated_share > 0.0:
            smooth = cv2.GaussianBlur(bank, (0, 0), p.correlation_px, borderType=cv2.BORDER_REFLECT)
            smooth /= np.float32(smooth.std())  # unit variance again, so the total sigma is unchanged
            white = bank_rng.standard_normal(size=(2 * h, 2 * w), dtype=np.float32)
            bank = np.float32(np.sqrt(1.0 - p.correlated_share)) * white + np.float32(np.sqrt(p.correlated_share)) * smooth
        self._bank = bank * np.float32(self.sigma_d_px)

    def _depth_table(self) -> np.ndarray:
        """uint16 mm for every quantised disparity level n (0 where the depth is out of range).

        z = f b / (n q), in float32 as a per-pixel computation would do it, so the table gives the
        same millimetres; levels past the table's end are closer than min_range_m."""
        p = self.params
        n_max = int(np.ceil(self._fb / p.subpixel / p.min_range_m)) + 2
        n = np.arange(n_max, dtype=np.int32)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.float32(self._fb / p.subpixel) / n.astype(np.float32)
        valid = (n > 0) & (z >= p.min_range_m) & (z <= p.max_range_m)
        mm = (np.where(valid, z, np.float32(0.0)) * np.float32(1000.0) + np.float32(0.5)).astype(np.uint16)
        mm[-1] = 0  # clipped levels: nearer than the table reaches
        return mm

    # -- drift -------------------------------------------------------------------------------
    def drift_disparity_px(self, stamp_ns: int) -> tuple[float, float, float]:
        """(offset, tilt_u, tilt_v) of the disparity drift (px) at stamp_ns; tilt per normalised image half."""
        p = self.params
        t_s = stamp_ns * 1e-9
        warm = 1.0 - np.exp(-t_s / p.drift_tau_s)
        wobble = self._wobble_px * warm * np.sin(2.0 * np.pi * t_s / p.drift_wobble_period_s + self._wobble_phase)
        return (
            float(self._drift_offset_px * warm + wobble),
            float(self._drift_tilt_px[0] * warm),
            float(self._drift_tilt_px[1] * warm),
        )

    def drift_depth_m(self, depth_m: np.ndarray, uv: np.ndarray, stamp_ns: int) -> np.ndarray:
        """Expected depth error (m, measured minus true, before quantisation) at pixels uv (..., 2)."""
        off, tu, tv = self.drift_disparity_px(stamp_ns)
        uv = np.asarray(uv, dtype=float)
        dd = off + tu * (uv[..., 0] - self.camera.cx) / (self.camera.width / 2.0) + tv * (uv[..., 1] - self.camera.cy) / (self.camera.height / 2.0)
        z = np.asarray(depth_m, dtype=float)
        return self._fb / (self._fb / z + dd) - z

    def _noise_window(self, rng: np.random.Generator) -> np.ndarray:
        """(H, W) disparity noise (px) for one frame: a window of the bank at a random offset and sign."""
        h, w = self.camera.height, self.camera.width
        oy = int(rng.integers(0, h + 1))
        ox = int(rng.integers(0, w + 1))
        win = self._bank[oy : oy + h, ox : ox + w]
        return win if rng.random() < 0.5 else -win

    # -- the frame ----------------------------------------------------------------------------
    def apply(self, depth_true_m: np.ndarray, stamp_ns: int) -> np.ndarray:
        """True depth z_C (H, W) in m (0, inf or NaN where nothing was hit) -> uint16 mm, 0 = invalid."""
        p = self.params
        h, w = self.camera.height, self.camera.width
        z = np.asarray(depth_true_m, dtype=np.float32)
        if z.shape != (h, w):
            raise ValueError(f"depth shape {z.shape} does not match camera {(h, w)}")
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(stamp_ns) & ((1 << 64) - 1), 0xF4]))
        hit = (z > 0.0) & (z < np.inf)  # NaN compares False
        z_far = np.where(hit, z, np.float32(np.inf))  # no hit = infinitely far
        if p.depth_scale != 1.0:
            z_far *= np.float32(p.depth_scale)

        # edges: largest depth step to an 8-neighbour (no hit counts as far away)
        z_hi = cv2.dilate(np.minimum(z_far, np.float32(2 * p.max_range_m)), None)
        z_lo = cv2.erode(z_far, None)
        edge = (z_hi - z_lo) > p.edge_threshold_m

        # 1. lateral jitter on edge pixels: take a random neighbour's depth
        found = cv2.findNonZero(edge.view(np.uint8))  # (x, y) in row-major order, as np.nonzero; faster
        found = np.empty((0, 2), np.intp) if found is None else found.reshape(-1, 2).astype(np.intp)
        xs, ys = found[:, 0], found[:, 1]
        if ys.size:
            off = np.clip(np.rint(rng.normal(0.0, p.lateral_sigma_px, size=(2, ys.size))), -1, 1).astype(np.intp)
            src_vals = z_far[np.clip(ys + off[0], 0, h - 1), np.clip(xs + off[1], 0, w - 1)]
            z_far[ys, xs] = src_vals
            hit[ys, xs] = src_vals < np.inf
            if p.flying_pixel_prob > 0.0:
                lo, hi = z_lo[ys, xs], z_hi[ys, xs]
                fly = (rng.random(ys.size) < p.flying_pixel_prob) & (hi <= p.max_range_m) & (lo < np.inf)
                t = rng.random(int(fly.sum())).astype(np.float32)
                z_far[ys[fly], xs[fly]] = lo[fly] + t * (hi[fly] - lo[fly])
                hit[ys[fly], xs[fly]] = True

        # 2. projector shadows from the (jittered) geometry, per row
        d_true = np.float32(self._fb) / z_far  # 0 where nothing was hit
        if p.projector_offset_x_m != 0.0 and hit.any():
            s = np.float32(p.projector_offset_x_m / p.baseline_m)
            u_p = self._cols - s * d_true
            # A pixel u is hidden when a pixel k columns towards the projector has a smaller projector
            # column (u_P = u - s d). Only k < s (d_max - d_min) can do that, so a one-sided running
            # minimum over that many columns (an erosion) is exact.
            d_max = float(np.max(d_true, where=hit, initial=0.0))
            d_min = float(np.min(d_true, where=hit, initial=np.inf))
            k_max = int(np.ceil(abs(s) * (d_max - d_min))) + 1
            shadow = np.zeros_like(hit)
            if s > 0:  # projector on +x: occluders are to the right
                u_p[~hit] = np.inf
                run_min = cv2.erode(u_p, np.ones((1, k_max), np.uint8), anchor=(0, 0), borderType=cv2.BORDER_CONSTANT, borderValue=np.inf)
                shadow[:, :-1] = u_p[:, :-1] > run_min[:, 1:] + np.float32(0.5)
            else:  # projector on -x: occluders are to the left
                u_p[~hit] = -np.inf
                run_max = cv2.dilate(u_p, np.ones((1, k_max), np.uint8), anchor=(k_max - 1, 0), borderType=cv2.BORDER_CONSTANT, borderValue=-np.inf)
                shadow[:, 1:] = u_p[:, 1:] < run_max[:, :-1] - np.float32(0.5)
                shadow &= hit
        else:
            shadow = np.zeros_like(hit)

        # 3.+4. disparity with drift and noise, quantised to 1/subpixel levels
        off0, tu, tv = self.drift_disparity_px(stamp_ns)
        # same order of float32 additions as d_true + (off0 + tu u + tv v + noise), so the same levels
        d = np.add(np.float32(off0) + np.float32(tu) * self._un, np.float32(tv) * self._vn)
        d += self._noise_window(rng)  # d is a new array: the bank is never written
        d += d_true
        d *= np.float32(1.0 / p.subpixel)
        d += np.float32(0.5)
        n = d.astype(np.int32)  # round half up; d > 0 where it matters
        np.clip(n, 0, self._lut.size - 1, out=n)

        # 5. invalid pixels: out of range is in the table (no hit gives a tiny disparity, too far);
        # shadows and edge dropouts are set explicitly
        out = self._lut[n]
        out[shadow] = 0
        if ys.size and p.edge_dropout_prob > 0.0:
            drop = rng.random(ys.size) < p.edge_dropout_prob
            out[ys[drop], xs[drop]] = 0
        return out
