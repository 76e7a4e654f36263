"""A part's solid shape as points in its frame O, and the narrowest width of their convex hull.

The points are what MuJoCo collides with: primitives (boxes by their corners, round ones sampled
on their circles) and the meshes whose role is "collision" or "both"; a visual-only mesh (a
piston rod's surface, a YCB object's scan) is left out, its collision geometry stands for it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from sim.errors import SceneError
from sim.parts.meshes import obj_vertices
from sim.parts.spec import PartSpec

_ROUND_SAMPLES = 64  # points per circle of a cylinder or capsule; the polygon's width is within 0.12% of the circle's


def _fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly even unit vectors (deterministic)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5.0 ** 0.5) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _primitive_points(kind: str, size: tuple[float, ...]) -> np.ndarray:
    """Points of one primitive in its own frame L (m)."""
    s = np.asarray(size, dtype=float)
    if kind == "box":
        return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * s[:3]
    if kind in ("cylinder", "capsule"):
        th = 2.0 * np.pi * np.arange(_ROUND_SAMPLES) / _ROUND_SAMPLES
        ring = np.stack([s[0] * np.cos(th), s[0] * np.sin(th), np.zeros_like(th)], axis=1)
        pts = [ring + [0.0, 0.0, s[1]], ring - [0.0, 0.0, s[1]]]
        if kind == "capsule":
            ball = s[0] * _fibonacci_sphere(4 * _ROUND_SAMPLES)
            pts += [ball + [0.0, 0.0, s[1]], ball - [0.0, 0.0, s[1]]]
        return np.concatenate(pts)
    if kind == "sphere":
        return s[0] * _fibonacci_sphere(4 * _ROUND_SAMPLES)
    raise SceneError(f"no point set for a primitive of kind {kind!r}")


def collision_points_O(spec: PartSpec) -> np.ndarray:
    """(N, 3) points in O whose convex hull is the hull of what the part collides with (m)."""
    pts = []
    for prim in spec.prims:
        if prim.kind == "mesh":
            continue  # a named mesh primitive comes with its own mesh geom below
        pts.append(_primitive_points(prim.kind, prim.size) @ np.asarray(prim.R_OL).T + np.asarray(prim.pos_O, dtype=float))
    for m in spec.meshes:
        if m.role in ("collision", "both") and m.asset.endswith(".obj"):
            pts.append(obj_vertices(spec.assets[m.asset]) * m.scale)
    if not pts:
        raise SceneError(f"part {spec.name!r} has no collision geometry")
    return np.concatenate(pts)


def narrowest_width_m(points: np.ndarray) -> float:
    """The minimum width of the convex hull of ``points`` over all directions (m): the smallest
    distance between two parallel planes that hold it between them.

    Exact: the minimum is taken either by a facet and the vertex farthest from it, or by two edges
    (Houle and Toussaint 1988), so the widths along the facet normals and along the cross products
    of every pair of hull edges hold it. A hull of more than 1500 edges is measured along its facet
    normals and 20000 even directions instead: an upper bound."""
    p = np.asarray(points, dtype=float)
    try:
        hull = ConvexHull(p)
    except (QhullError, ValueError):
        return 0.0  # flat (or fewer than 4 points): no width
    v = p[hull.vertices]
    v = v - v.mean(axis=0)

    def widths(n: np.ndarray) -> np.ndarray:
        proj = v @ n.T
        return proj.max(axis=0) - proj.min(axis=0)

    normals = hull.equations[:, :3]
    best = float(widths(normals).min())
    edges = set()
    for tri in hull.simplices:
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            edges.add((min(a, b), max(a, b)))
    e = np.array([p[b] - p[a] for a, b in edges])
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    if len(e) <= 1500:
        i, j = np.triu_indices(len(e), k=1)
        for start in range(0, len(i), 20000):  # in chunks: 20000 directions x hull vertices at a time
            n = np.cross(e[i[start:start + 20000]], e[j[start:start + 20000]])
            norm = np.linalg.norm(n, axis=1)
            keep = norm > 1e-9  # parallel edges give no direction
            if keep.any():
                best = min(best, float(widths(n[keep] / norm[keep, None]).min()))
    else:
        dirs = _fibonacci_sphere(20000)
        best = min(best, float(widths(dirs).min()))
    return best
