"""Analytic depth images of simple scenes (for tests and benchmarks; not used by the service).

Exact ray casting of vertical prisms (boxes, standing cylinders, rings), lying cylinders, the bin's
walls and the calibration markers on a floor plane, through a PinholeCamera at pose X_WC. Depth is
z_C in metres (float32), 0 where a ray hits nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import X_WC_looking_down
from services.vision.algorithm.cell_model import BinGeometry, CellModel


@dataclass(frozen=True)
class Box:
    """Box with vertical sides: centre (x, y) in W, yaw (rad), sizes (m), bottom at base_z_m."""

    x_m: float
    y_m: float
    yaw_rad: float
    size_x_m: float
    size_y_m: float
    height_m: float
    base_z_m: float = 0.0


@dataclass(frozen=True)
class Cylinder:
    """Standing cylinder (axis along z_W); inner_radius_m > 0 makes it a ring (a hole through it)."""

    x_m: float
    y_m: float
    radius_m: float
    height_m: float
    inner_radius_m: float = 0.0
    base_z_m: float = 0.0


@dataclass(frozen=True)
class LyingCylinder:
    """Cylinder lying on the floor (axis horizontal at yaw), resting on base_z_m."""

    x_m: float
    y_m: float
    yaw_rad: float
    radius_m: float
    length_m: float
    base_z_m: float = 0.0


def _slab(o: np.ndarray, d: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - o) / d
        t1 = (hi - o) / d
    a, b = np.minimum(t0, t1), np.maximum(t0, t1)
    par = d == 0
    if np.any(par):
        inside = (o >= lo) & (o <= hi)
        a = np.where(par, np.where(inside, -np.inf, np.inf), a)
        b = np.where(par, np.where(inside, np.inf, -np.inf), b)
    return a, b


def _circle(ox, oy, dx, dy, r):
    """Interval of t where the ray's x-y is within radius r of the origin (empty: t0 > t1)."""
    a = dx * dx + dy * dy
    b = 2 * (ox * dx + oy * dy)
    c = ox * ox + oy * oy - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        t0 = (-b - sq) / (2 * a)
        t1 = (-b + sq) / (2 * a)
    bad = disc < 0
    return np.where(bad, np.inf, t0), np.where(bad, -np.inf, t1)


def _hit_t(shape, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """First t >= 0 of the ray o + t d (o (3,), d (N, 3)) entering the shape; inf if none."""
    if isinstance(shape, Box):
        c, s = np.cos(shape.yaw_rad), np.sin(shape.yaw_rad)
        ox, oy = o[0] - shape.x_m, o[1] - shape.y_m
        lx = c * ox + s * oy
        ly = -s * ox + c * oy
        dlx = c * d[:, 0] + s * d[:, 1]
        dly = -s * d[:, 0] + c * d[:, 1]
        a1, b1 = _slab(np.full(len(d), lx), dlx, -shape.size_x_m / 2, shape.size_x_m / 2)
        a2, b2 = _slab(np.full(len(d), ly), dly, -shape.size_y_m / 2, shape.size_y_m / 2)
        a3, b3 = _slab(np.full(len(d), o[2]), d[:, 2], shape.base_z_m, shape.base_z_m + shape.height_m)
        t0 = np.maximum(np.maximum(a1, a2), a3)
        t1 = np.minimum(np.minimum(b1, b2), b3)
        return np.where((t0 <= t1) & (t1 >= 0), np.maximum(t0, 0), np.inf)
    if isinstance(shape, Cylinder):
        ox, oy = o[0] - shape.x_m, o[1] - shape.y_m
        a1, b1 = _circle(ox, oy, d[:, 0], d[:, 1], shape.radius_m)
        a3, b3 = _slab(np.full(len(d), o[2]), d[:, 2], shape.base_z_m, shape.base_z_m + shape.height_m)
        t0, t1 = np.maximum(a1, a3), np.minimum(b1, b3)
        t = np.where((t0 <= t1) & (t1 >= 0), np.maximum(t0, 0), np.inf)
        if shape.inner_radius_m > 0:
            i0, i1 = _circle(ox, oy, d[:, 0], d[:, 1], shape.inner_radius_m)
            in_hole = (t >= i0) & (t <= i1)
            t = np.where(in_hole, np.where(i1 <= t1, i1, np.inf), t)
        return t
    if isinstance(shape, LyingCylinder):
        c, s = np.cos(shape.yaw_rad), np.sin(shape.yaw_rad)
        ox, oy, oz = o[0] - shape.x_m, o[1] - shape.y_m, o[2] - (shape.base_z_m + shape.radius_m)
        la = c * ox + s * oy  # along the axis
        lb = -s * ox + c * oy  # across, horizontal
        da = c * d[:, 0] + s * d[:, 1]
        db = -s * d[:, 0] + c * d[:, 1]
        a1, b1 = _circle(lb, oz, db, d[:, 2], shape.radius_m)
        a2, b2 = _slab(np.full(len(d), la), da, -shape.length_m / 2, shape.length_m / 2)
        t0, t1 = np.maximum(a1, a2), np.minimum(b1, b2)
        return np.where((t0 <= t1) & (t1 >= 0), np.maximum(t0, 0), np.inf)
    raise TypeError(f"unknown shape {shape!r}")


def bin_walls(bin_geometry: BinGeometry, wall_height_m: float, wall_thickness_m: float = 0.01) -> list[Box]:
    """The bin's four walls as boxes around its inner rectangle."""
    b, t, hgt = bin_geometry, wall_thickness_m, wall_height_m
    cx, cy = (b.x_min_m + b.x_max_m) / 2, (b.y_min_m + b.y_max_m) / 2
    lx, ly = b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m
    z = b.floor_z_m
    return [
        Box(cx, b.y_min_m - t / 2, 0.0, lx + 2 * t, t, hgt, z),
        Box(cx, b.y_max_m + t / 2, 0.0, lx + 2 * t, t, hgt, z),
        Box(b.x_min_m - t / 2, cy, 0.0, t, ly, hgt, z),
        Box(b.x_max_m + t / 2, cy, 0.0, t, ly, hgt, z),
    ]


def marker_boxes(markers_W: np.ndarray, size_m: float = 0.04, floor_z_m: float = 0.0) -> list[Box]:
    """Square marker plates whose top-centre is at each marker's world coordinate."""
    return [Box(float(m[0]), float(m[1]), 0.0, size_m, size_m, float(m[2]) - floor_z_m, floor_z_m) for m in markers_W]


def render_depth(camera: PinholeCamera, X_WC: np.ndarray, shapes: list, floor_z_m: float = 0.0) -> np.ndarray:
    """Depth image z_C (H, W) float32 in m of the shapes on the floor plane z = floor_z_m."""
    rays_C = camera.rays_C().reshape(-1, 3)
    d = rays_C @ X_WC[:3, :3].T  # t along d is the depth z_C, since rays_C has z = 1
    o = X_WC[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (floor_z_m - o[2]) / d[:, 2]
    t = np.where(t > 0, t, np.inf)
    t = t.reshape(camera.height, camera.width)
    d = d.reshape(camera.height, camera.width, 3)
    X_CW = np.linalg.inv(X_WC)
    for sh in shapes:
        # only the pixels inside the projection of the shape's bounding box
        c = _bounding_corners(sh) @ X_CW[:3, :3].T + X_CW[:3, 3]
        if np.all(c[:, 2] <= 0):
            continue
        if np.any(c[:, 2] <= 0):
            r0, r1, c0, c1 = 0, camera.height, 0, camera.width
        else:
            uv = camera.project(c)
            c0 = max(int(np.floor(uv[:, 0].min())) - 1, 0)
            c1 = min(int(np.ceil(uv[:, 0].max())) + 2, camera.width)
            r0 = max(int(np.floor(uv[:, 1].min())) - 1, 0)
            r1 = min(int(np.ceil(uv[:, 1].max())) + 2, camera.height)
            if c0 >= c1 or r0 >= r1:
                continue
        sub = d[r0:r1, c0:c1].reshape(-1, 3)
        t[r0:r1, c0:c1] = np.minimum(t[r0:r1, c0:c1], _hit_t(sh, o, sub).reshape(r1 - r0, c1 - c0))
    t = np.where(np.isfinite(t), t, 0.0)
    return t.astype(np.float32)


def _bounding_corners(sh) -> np.ndarray:
    """(8, 3) corners of an axis-aligned box in W that contains the shape."""
    if isinstance(sh, Box):
        r = 0.5 * np.hypot(sh.size_x_m, sh.size_y_m)
        z0, z1 = sh.base_z_m, sh.base_z_m + sh.height_m
    elif isinstance(sh, Cylinder):
        r = sh.radius_m
        z0, z1 = sh.base_z_m, sh.base_z_m + sh.height_m
    else:
        r = 0.5 * np.hypot(sh.length_m, 2 * sh.radius_m)
        z0, z1 = sh.base_z_m, sh.base_z_m + 2 * sh.radius_m
    return np.array([[sh.x_m + sx * r, sh.y_m + sy * r, z] for sx in (-1, 1) for sy in (-1, 1) for z in (z0, z1)])


def default_cell(camera: PinholeCamera | None = None) -> tuple[CellModel, float]:
    """A cell like the paper's: camera 1.09 m above the bin floor (z = 0) looking straight down at a
    0.40 x 0.30 m bin with 0.12 m walls; three markers on posts outside the bin. Returns (cell, wall height)."""
    cam = camera or PinholeCamera.kinect_v1()
    X_WC = X_WC_looking_down([0.0, 0.0, 1.09])
    b = BinGeometry(-0.20, 0.20, -0.15, 0.15, 0.0, 0.12)
    markers = np.array([[-0.40, 0.30, 0.05], [0.40, 0.30, 0.08], [-0.40, -0.30, 0.11]])
    return CellModel(cam, X_WC, b, markers), 0.12


def cell_shapes(cell: CellModel, wall_height_m: float) -> list:
    """Static parts of the cell seen by the camera: bin walls and marker plates."""
    return bin_walls(cell.bin, wall_height_m) + marker_boxes(cell.markers_W, floor_z_m=cell.bin.floor_z_m)


def random_pile(rng: np.random.Generator, bin_geometry: BinGeometry, n_parts: int) -> list:
    """Parts dropped one by one at random places: each rests on the highest thing under its footprint."""
    b = bin_geometry
    res = 0.002
    nx, ny = int((b.x_max_m - b.x_min_m) / res), int((b.y_max_m - b.y_min_m) / res)
    hm = np.zeros((ny, nx))
    gx = b.x_min_m + (np.arange(nx) + 0.5) * res
    gy = b.y_min_m + (np.arange(ny) + 0.5) * res
    X, Y = np.meshgrid(gx, gy)
    parts = []
    for _ in range(n_parts):
        kind = rng.choice(["box", "box", "lying", "standing", "ring"])
        x = rng.uniform(b.x_min_m + 0.03, b.x_max_m - 0.03)
        y = rng.uniform(b.y_min_m + 0.03, b.y_max_m - 0.03)
        yaw = rng.uniform(-np.pi, np.pi)
        c, s = np.cos(yaw), np.sin(yaw)
        lx, ly = (X - x) * c + (Y - y) * s, -(X - x) * s + (Y - y) * c
        if kind == "box":
            sx, sy, h = rng.uniform(0.03, 0.07), rng.uniform(0.015, 0.035), rng.uniform(0.012, 0.04)
            fp = (np.abs(lx) <= sx / 2) & (np.abs(ly) <= sy / 2)
            base = float(hm[fp].max()) if fp.any() else 0.0
            parts.append(Box(x, y, yaw, sx, sy, h, base))
            top = base + h
        elif kind == "lying":
            r, length = rng.uniform(0.008, 0.02), rng.uniform(0.04, 0.08)
            fp = (np.abs(lx) <= length / 2) & (np.abs(ly) <= r)
            base = float(hm[fp].max()) if fp.any() else 0.0
            parts.append(LyingCylinder(x, y, yaw, r, length, base))
            top = base + 2 * r
        else:
            r, h = rng.uniform(0.012, 0.03), rng.uniform(0.012, 0.035)
            inner = rng.uniform(0.4, 0.6) * r if kind == "ring" else 0.0
            fp = np.hypot(X - x, Y - y) <= r
            base = float(hm[fp].max()) if fp.any() else 0.0
            parts.append(Cylinder(x, y, r, h, inner, base))
            top = base + h
        hm[fp] = top
    return parts
