"""Part factories: the piston rod from its CAD file, procedural metal blanks and toys (seeded)."""

from __future__ import annotations

import numpy as np

from binpick.cell.parts import PartCAD, load_part
from sim.parts.piston_rod import STEEL_RGBA, piston_rod_primitives, piston_rod_visual_obj
from sim.parts.primitives import Primitive, ring_of_boxes, rot_z
from sim.parts.spec import MeshGeom, PartSpec

STEEL_KG_M3 = 7850.0
ALUMINIUM_KG_M3 = 2700.0
BRASS_KG_M3 = 8500.0
PLASTIC_KG_M3 = 1050.0  # ABS
WOOD_KG_M3 = 650.0  # beech toy blocks


def piston_rod(name: str, cad: PartCAD | None = None, density_scale: float = 1.0) -> PartSpec:
    """A piston rod as in its CAD file; density_scale models one instance's manufacturing spread.

    Contacts use the ring of boxes (a mesh would be one convex hull and fill the bores); the depth
    camera sees one surface mesh with round bores.
    """
    cad = cad if cad is not None else load_part("piston_rod")
    asset = f"{name}_visual.obj"
    return PartSpec(name, "piston_rod", cad.density_kg_m3 * density_scale,
                    tuple(piston_rod_primitives(cad.geometry)), meshes=(MeshGeom(asset, 1.0, "visual"),),
                    assets={asset: _visual_obj(cad)}, rgba=STEEL_RGBA, prims_visible=False)


_VISUAL_CACHE: dict = {}


def _visual_obj(cad: PartCAD) -> bytes:
    key = repr(sorted(cad.geometry.items()))
    if key not in _VISUAL_CACHE:
        _VISUAL_CACHE[key] = piston_rod_visual_obj(cad.geometry)
    return _VISUAL_CACHE[key]


def box(name: str, size_m, density_kg_m3: float, kind: str, rgba=STEEL_RGBA) -> PartSpec:
    """A solid box of full extents size_m (m)."""
    s = tuple(0.5 * float(x) for x in size_m)
    return PartSpec(name, kind, density_kg_m3, (Primitive("box", s, (0.0, 0.0, 0.0), rgba=rgba),))


def cylinder(name: str, radius_m: float, length_m: float, density_kg_m3: float, kind: str,
             rgba=STEEL_RGBA) -> PartSpec:
    """A solid cylinder along z_O."""
    return PartSpec(name, kind, density_kg_m3,
                    (Primitive("cylinder", (radius_m, 0.5 * length_m), (0.0, 0.0, 0.0), rgba=rgba),))


def metal_blank(name: str, rng: np.random.Generator) -> PartSpec:
    """A raw metal part: plate, round bar, L-bracket, washer or T-piece; steel, aluminium or brass."""
    kind = int(rng.integers(5))
    mat = rng.choice([STEEL_KG_M3, ALUMINIUM_KG_M3, BRASS_KG_M3], p=[0.6, 0.3, 0.1])
    grey = float(rng.uniform(0.45, 0.7))
    rgba = (grey, grey, grey * (1.1 if mat == BRASS_KG_M3 else 1.0), 1.0)
    if mat == BRASS_KG_M3:
        rgba = (0.75, 0.6, 0.3, 1.0)
    if kind == 0:  # plate
        s = (rng.uniform(0.04, 0.09), rng.uniform(0.03, 0.06), rng.uniform(0.006, 0.015))
        return box(name, s, mat, "metal_blank", rgba)
    if kind == 1:  # round bar
        return cylinder(name, rng.uniform(0.008, 0.018), rng.uniform(0.05, 0.10), mat, "metal_blank", rgba)
    if kind == 2:  # L-bracket
        L, w, t = rng.uniform(0.04, 0.07), rng.uniform(0.02, 0.04), rng.uniform(0.004, 0.008)
        prims = (Primitive("box", (L / 2, w / 2, t / 2), (0.0, 0.0, 0.0), rgba=rgba),
                 Primitive("box", (t / 2, w / 2, L / 2 - t / 2), (L / 2 - t / 2, 0.0, L / 2), rgba=rgba))
        return PartSpec(name, "metal_blank", mat, prims)
    if kind == 3:  # washer / flange ring
        ro = rng.uniform(0.02, 0.035)
        ri = ro * rng.uniform(0.4, 0.6)
        t = rng.uniform(0.004, 0.01)
        return PartSpec(name, "metal_blank", mat, tuple(ring_of_boxes((0, 0, 0), ri, ro, t / 2, 12, rgba)))
    # T-piece
    L, w, t = rng.uniform(0.05, 0.08), rng.uniform(0.012, 0.02), rng.uniform(0.008, 0.014)
    prims = (Primitive("box", (L / 2, w / 2, t / 2), (0.0, 0.0, 0.0), rgba=rgba),
             Primitive("box", (w / 2, L / 3, t / 2), (L / 2 - w / 2, 0.0, 0.0), rgba=rgba))
    return PartSpec(name, "metal_blank", mat, prims)


_TOY_COLOURS = ((0.85, 0.15, 0.15, 1), (0.15, 0.4, 0.85, 1), (0.95, 0.8, 0.1, 1), (0.2, 0.7, 0.3, 1))
_WOOD_COLOURS = ((0.75, 0.55, 0.35, 1), (0.65, 0.45, 0.25, 1))


def toy(name: str, rng: np.random.Generator, wooden: bool) -> PartSpec:
    """A plastic or wooden toy: block, cylinder, arch, ring, cross or ball."""
    dens = WOOD_KG_M3 if wooden else PLASTIC_KG_M3
    kind = "toy_wood" if wooden else "toy_plastic"
    cols = _WOOD_COLOURS if wooden else _TOY_COLOURS
    rgba = cols[int(rng.integers(len(cols)))]
    shape = int(rng.integers(6))
    if shape == 0:
        return box(name, rng.uniform(0.025, 0.06, 3), dens, kind, rgba)
    if shape == 1:
        return cylinder(name, rng.uniform(0.012, 0.025), rng.uniform(0.03, 0.07), dens, kind, rgba)
    if shape == 2:  # arch: two posts and a lintel
        w, h, t = rng.uniform(0.05, 0.08), rng.uniform(0.03, 0.05), rng.uniform(0.02, 0.03)
        p = 0.012
        prims = (Primitive("box", (w / 2, t / 2, p / 2), (0.0, 0.0, h / 2 - p / 2), rgba=rgba),
                 Primitive("box", (p / 2, t / 2, h / 2 - p / 2), (w / 2 - p / 2, 0.0, -p / 2), rgba=rgba),
                 Primitive("box", (p / 2, t / 2, h / 2 - p / 2), (-w / 2 + p / 2, 0.0, -p / 2), rgba=rgba))
        return PartSpec(name, kind, dens, prims)
    if shape == 3:  # stacking ring
        ro = rng.uniform(0.025, 0.04)
        return PartSpec(name, kind, dens, tuple(ring_of_boxes((0, 0, 0), 0.55 * ro, ro, 0.01, 10, rgba)))
    if shape == 4:  # cross
        L, w = rng.uniform(0.05, 0.08), rng.uniform(0.015, 0.025)
        prims = (Primitive("box", (L / 2, w / 2, w / 2), (0, 0, 0), rgba=rgba),
                 Primitive("box", (L / 2, w / 2, w / 2), (0, 0, 0), rot_z(np.pi / 2), rgba=rgba))
        return PartSpec(name, kind, dens, prims)
    return PartSpec(name, kind, dens, (Primitive("sphere", (rng.uniform(0.015, 0.03),), (0, 0, 0), rgba=rgba),))
