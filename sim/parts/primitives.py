"""Geometric primitives a part is built from, with exact mass properties as MuJoCo computes them.

A part is a list of primitives in its object frame O. MuJoCo sums the geoms of a body (overlaps count
twice), and so do these functions, so the CAD data written from them equals MuJoCo's body inertia.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Primitive:
    """One MuJoCo geom of a part, in O.

    kind: "box" (size = half extents), "cylinder" (size = [radius, half height] along local z),
    "sphere" (size = [radius]), "capsule" (size = [radius, half length of the cylinder part]) or
    "mesh" (mesh_name, with mass properties given by the caller).
    """

    kind: str
    size: tuple[float, ...]
    pos_O: tuple[float, float, float]
    R_OL: np.ndarray = field(default_factory=lambda: np.eye(3))
    mesh_name: str = ""
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)

    def volume_m3(self) -> float:
        s = self.size
        if self.kind == "box":
            return 8.0 * s[0] * s[1] * s[2]
        if self.kind == "cylinder":
            return np.pi * s[0] ** 2 * 2.0 * s[1]
        if self.kind == "sphere":
            return 4.0 / 3.0 * np.pi * s[0] ** 3
        if self.kind == "capsule":
            return np.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * np.pi * s[0] ** 3
        raise ValueError(f"no closed-form volume for {self.kind!r}")

    def inertia_local_per_mass(self) -> np.ndarray:
        """3x3 inertia about the primitive's own centre, in its local axes, per kg (m^2)."""
        s = self.size
        if self.kind == "box":
            a, b, c = (2.0 * x for x in s)
            return np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
        if self.kind == "cylinder":
            r, h = s[0], 2.0 * s[1]
            ixx = (3.0 * r * r + h * h) / 12.0
            return np.diag([ixx, ixx, r * r / 2.0])
        if self.kind == "sphere":
            return np.eye(3) * 0.4 * s[0] ** 2
        raise ValueError(f"no closed-form inertia for {self.kind!r}")


def mass_properties(prims: list[Primitive], density_kg_m3: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass p_OC (m) and inertia about the COM in O's axes (kg m^2)."""
    masses = np.array([density_kg_m3 * p.volume_m3() for p in prims])
    pos = np.array([p.pos_O for p in prims], dtype=float)
    m = float(masses.sum())
    c = (masses[:, None] * pos).sum(axis=0) / m
    inertia = np.zeros((3, 3))
    for mi, p, r in zip(masses, prims, pos):
        I_local = mi * p.inertia_local_per_mass()
        d = r - c
        inertia += p.R_OL @ I_local @ p.R_OL.T + mi * (d @ d * np.eye(3) - np.outer(d, d))
    return m, c, 0.5 * (inertia + inertia.T)


def principal_axes(I_C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ascending principal moments and a right-handed rotation R_OP whose columns are the axes.

    Sign convention (so the file is reproducible): each axis has a non-negative largest component.
    """
    w, v = np.linalg.eigh(I_C)
    for k in range(3):
        i = int(np.argmax(np.abs(v[:, k])))
        if v[i, k] < 0.0:
            v[:, k] = -v[:, k]
    if np.linalg.det(v) < 0.0:
        v[:, 2] = -v[:, 2]
    return w, v


def rot_z(theta_rad: float) -> np.ndarray:
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def ring_of_boxes(
    centre_O: tuple[float, float, float],
    inner_radius_m: float,
    outer_radius_m: float,
    half_height_m: float,
    n_segments: int,
    rgba=(0.6, 0.6, 0.65, 1.0),
) -> list[Primitive]:
    """A ring (annulus about z_O) of n boxes; a mesh would become one convex hull and fill the hole.

    Each box spans the radial band and is as long as the outer polygon's side, so the ring has no
    slits on its outside and its bore is a regular n-gon of inradius inner_radius_m.
    """
    radial_half = 0.5 * (outer_radius_m - inner_radius_m)
    r_mid = 0.5 * (outer_radius_m + inner_radius_m)
    tangential_half = outer_radius_m * np.tan(np.pi / n_segments)
    out = []
    for k in range(n_segments):
        th = 2.0 * np.pi * k / n_segments
        pos = (
            centre_O[0] + r_mid * np.cos(th),
            centre_O[1] + r_mid * np.sin(th),
            centre_O[2],
        )
        out.append(
            Primitive("box", (radial_half, tangential_half, half_height_m), pos, rot_z(th), rgba=rgba)
        )
    return out


def _annulus_mesh(centre, r_in: float, r_out: float, half_h: float, n: int, v0: int):
    """Vertices and 1-based faces of a closed ring about z (n segments), vertex indices from v0."""
    th = 2.0 * np.pi * np.arange(n) / n
    c, s_ = np.cos(th), np.sin(th)
    verts = []
    for r in (r_out, r_in):
        for z in (half_h, -half_h):
            verts += [(centre[0] + r * ci, centre[1] + r * si, centre[2] + z) for ci, si in zip(c, s_)]
    ot, ob, it, ib = (v0 + k * n for k in range(4))
    faces = []
    for k in range(n):
        a, b = k, (k + 1) % n
        faces += [(ot + a, ob + a, ob + b), (ot + a, ob + b, ot + b)]  # outer wall
        faces += [(it + a, it + b, ib + b), (it + a, ib + b, ib + a)]  # inner wall (faces the bore)
        faces += [(ot + a, ot + b, it + b), (ot + a, it + b, it + a)]  # top
        faces += [(ob + a, ib + b, ob + b), (ob + a, ib + a, ib + b)]  # bottom
    return verts, faces


def _box_mesh(centre, half, v0: int):
    sx, sy, sz = half
    verts = [(centre[0] + x * sx, centre[1] + y * sy, centre[2] + z * sz)
             for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    q = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = []
    for a, b, c, d in q:
        faces += [(v0 + a, v0 + b, v0 + c), (v0 + a, v0 + c, v0 + d)]
    return verts, faces


def obj_text(parts: list[tuple[list, list]]) -> bytes:
    """OBJ file bytes from (vertices, 1-based faces) pairs."""
    lines = []
    for verts, faces in parts:
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    for _, faces in parts:
        lines += [f"f {a} {b} {c}" for a, b, c in faces]
    return ("\n".join(lines) + "\n").encode()
