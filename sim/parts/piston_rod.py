"""The known part: a piston (connecting) rod built from boxes, from the dimensions in its CAD file.

Run ``python -m sim.parts.piston_rod`` to (re)compute the derived CAD fields (mass, centre of mass,
inertia, principal axes, extent) of ``config/parts/piston_rod.json`` from its ``geometry`` section.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from binpick.cell.parts import CONFIG_DIR
from sim.parts.primitives import (
    Primitive,
    _annulus_mesh,
    _box_mesh,
    mass_properties,
    obj_text,
    principal_axes,
    ring_of_boxes,
)

STEEL_RGBA = (0.55, 0.57, 0.6, 1.0)


def piston_rod_primitives(geometry: dict) -> list[Primitive]:
    """Boxes of the rod in O: big-end ring at the origin, small-end ring on +x_O, a flat shank between."""
    t_half = 0.5 * geometry["thickness_m"]
    big, small, shank = geometry["big_end"], geometry["small_end"], geometry["shank"]
    n = int(geometry["ring_segments"])
    r_bo, r_so = 0.5 * big["outer_d_m"], 0.5 * small["outer_d_m"]
    prims = ring_of_boxes((0.0, 0.0, 0.0), 0.5 * big["bore_d_m"], r_bo, t_half, n, STEEL_RGBA)
    xs = float(small["centre_x_m"])
    prims += ring_of_boxes((xs, 0.0, 0.0), 0.5 * small["bore_d_m"], r_so, t_half, n, STEEL_RGBA)
    # The shank reaches a little into both rings so the part has no crevice at the joints.
    x0, x1 = r_bo - 0.002, xs - r_so + 0.002
    prims.append(
        Primitive(
            "box",
            (0.5 * (x1 - x0), 0.5 * shank["width_m"], 0.5 * shank["thickness_m"]),
            (0.5 * (x0 + x1), 0.0, 0.0),
            rgba=STEEL_RGBA,
        )
    )
    return prims


def piston_rod_visual_obj(geometry: dict, n_segments: int = 48) -> bytes:
    """One surface mesh of the rod with round bores, for rendering: one draw call instead of 33 boxes."""
    t_half = 0.5 * geometry["thickness_m"]
    big, small, shank = geometry["big_end"], geometry["small_end"], geometry["shank"]
    xs = float(small["centre_x_m"])
    r_bo, r_so = 0.5 * big["outer_d_m"], 0.5 * small["outer_d_m"]
    v_big, f_big = _annulus_mesh((0.0, 0.0, 0.0), 0.5 * big["bore_d_m"], r_bo, t_half, n_segments, 1)
    v_small, f_small = _annulus_mesh((xs, 0.0, 0.0), 0.5 * small["bore_d_m"], r_so, t_half, n_segments,
                                     1 + len(v_big))
    x0, x1 = r_bo - 0.002, xs - r_so + 0.002
    v_sh, f_sh = _box_mesh((0.5 * (x0 + x1), 0.0, 0.0), (0.5 * (x1 - x0), 0.5 * shank["width_m"],
                           0.5 * shank["thickness_m"]), 1 + len(v_big) + len(v_small))
    return obj_text([(v_big, f_big), (v_small, f_small), (v_sh, f_sh)])


def cad_fields(geometry: dict, density_kg_m3: float) -> dict:
    """Derived CAD data of the rod (JSON-ready) from its geometry."""
    prims = piston_rod_primitives(geometry)
    m, c, I_C = mass_properties(prims, density_kg_m3)
    moments, R_OP = principal_axes(I_C)
    big, small = geometry["big_end"], geometry["small_end"]
    xs = float(small["centre_x_m"])
    extent = [0.5 * big["outer_d_m"] + xs + 0.5 * small["outer_d_m"], big["outer_d_m"], geometry["thickness_m"]]
    return {
        "mass_kg": m,
        "com_O_m": c.tolist(),
        "inertia_com_O_kgm2": I_C.tolist(),
        "principal_moments_kgm2": moments.tolist(),
        "principal_axes_O": R_OP.tolist(),
        "thickness_m": geometry["thickness_m"],
        "extent_O_m": extent,
        "bores": [
            {"name": "big_end", "centre_O_m": [0.0, 0.0, 0.0], "axis_O": [0.0, 0.0, 1.0],
             "diameter_m": big["bore_d_m"], "depth_m": geometry["thickness_m"]},
            {"name": "small_end", "centre_O_m": [xs, 0.0, 0.0], "axis_O": [0.0, 0.0, 1.0],
             "diameter_m": small["bore_d_m"], "depth_m": geometry["thickness_m"]},
        ],
    }


def write_cad(path: Path = CONFIG_DIR / "piston_rod.json") -> dict:
    """Recompute the derived fields of the rod's CAD file in place; returns the new content."""
    with open(path, encoding="utf-8") as f:
        d = json.load(f)
    d.update(cad_fields(d["geometry"], d["density_kg_m3"]))
    with open(path, "w", encoding="utf-8") as f:
        json.dump(d, f, indent=2)
        f.write("\n")
    return d


if __name__ == "__main__":
    out = write_cad()
    print(json.dumps({k: out[k] for k in ("mass_kg", "com_O_m", "principal_moments_kgm2")}, indent=2))
