"""Test parts built from a 2-D footprint extruded to a thickness, inertia from the same samples.

The piston (connecting) rod: part frame O at the big-end bore centre, x_O along the rod towards the
small end, z_O the plate normal, mid-plane z_O = 0. Symmetric under Rot(x, pi) about its COM (which
lies on the x_O axis).
"""

from __future__ import annotations

import numpy as np

from services.estimation.grasp import Bore, PartDescription

STEEL_KG_M3 = 7850.0
ROD_LENGTH_M = 0.14  # big-end centre to small-end centre
BIG_R_OUT, BIG_R_IN = 0.035, 0.020
SMALL_R_OUT, SMALL_R_IN = 0.018, 0.011
SHANK_HALF_WIDTH = 0.010
THICKNESS_M = 0.020


def rod_footprint(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """True where (x, y) in O lies on the rod's material (top view)."""
    r_big = np.hypot(x, y)
    r_small = np.hypot(x - ROD_LENGTH_M, y)
    big = (r_big <= BIG_R_OUT) & (r_big >= BIG_R_IN)
    small = (r_small <= SMALL_R_OUT) & (r_small >= SMALL_R_IN)
    shank = (x >= 0.0) & (x <= ROD_LENGTH_M) & (np.abs(y) <= SHANK_HALF_WIDTH) & (r_big >= BIG_R_IN) & (
        r_small >= SMALL_R_IN
    )
    return big | small | shank


def box_footprint(length_m: float, width_m: float):
    return lambda x, y: (np.abs(x) <= length_m / 2) & (np.abs(y) <= width_m / 2)


def part_from_footprint(
    name, footprint, bbox, thickness_m, bores=(), symmetric_rot_x=False, step_m=0.0015, nz=6
) -> PartDescription:
    """Uniform-density part: footprint sampled on a grid (step_m), nz layers through the thickness."""
    (x0, x1), (y0, y1) = bbox
    # Cell centres at (k + 1/2) step: a grid symmetric about the O axes, so symmetric footprints
    # give exactly symmetric samples.
    xs = (np.arange(np.floor(x0 / step_m), np.ceil(x1 / step_m)) + 0.5) * step_m
    ys = (np.arange(np.floor(y0 / step_m), np.ceil(y1 / step_m)) + 0.5) * step_m
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    keep = footprint(X, Y)
    zs = (np.arange(nz) + 0.5) / nz * thickness_m - thickness_m / 2
    pts = np.array([[x, y, z] for x, y in zip(X[keep], Y[keep]) for z in zs])
    dm = STEEL_KG_M3 * step_m * step_m * thickness_m / nz
    mass = dm * pts.shape[0]
    c = pts.mean(axis=0)
    d = pts - c
    I = dm * (np.sum(d * d) * np.eye(3) - d.T @ d)
    sym = (np.diag([1.0, -1.0, -1.0]),) if symmetric_rot_x else ()
    return PartDescription(
        name=name,
        mass_kg=mass,
        p_OC=c,
        inertia_C_O=0.5 * (I + I.T),
        thickness_m=thickness_m,
        bores=tuple(bores),
        sample_points_O=pts,
        symmetry_rotations_O=sym,
        mass_std_kg=0.01 * mass,
        principal_moments_std_kgm2=0.02 * np.sort(np.linalg.eigvalsh(I)),
    )


def piston_rod(symmetric: bool = True) -> PartDescription:
    z = np.array([0.0, 0.0, 1.0])
    bores = (
        Bore(np.zeros(3), z, 2 * BIG_R_IN, THICKNESS_M),
        Bore(np.array([ROD_LENGTH_M, 0.0, 0.0]), z, 2 * SMALL_R_IN, THICKNESS_M),
    )
    return part_from_footprint(
        "piston_rod",
        rod_footprint,
        ((-BIG_R_OUT, ROD_LENGTH_M + SMALL_R_OUT), (-BIG_R_OUT, BIG_R_OUT)),
        THICKNESS_M,
        bores,
        symmetric_rot_x=symmetric,
    )


def render_flat_part_depth(camera, X_CO, footprint, thickness_m, floor_depth_m):
    """Depth image (H, W) in m of a flat part whose plane is normal to the optical axis, over a floor.

    The part's top face (z_O = +thickness/2 faces the camera when z_O = -z_C) lies at the depth of
    the point X_CO (0, 0, +t/2)."""
    top = X_CO[:3, :3] @ np.array([0, 0, thickness_m / 2]) + X_CO[:3, 3]
    z_top = top[2]
    rays = camera.rays_C()
    p_C = rays * z_top
    R, p = X_CO[:3, :3], X_CO[:3, 3]
    p_O = (p_C - p) @ R  # R^T (p_C - p) row-wise
    on = footprint(p_O[..., 0], p_O[..., 1])
    depth = np.full(camera.shape, floor_depth_m)
    depth[on] = z_top
    return depth
