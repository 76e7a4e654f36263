"""Seeded piles like the paper's Fig. 8, dropped into the bin and settled.

Pile types: "identical_metal" (piston rods, Fig. 8a), "mixed_metal" (metal blanks, 8b), "toys"
(plastic and wooden toys, 8c), "all_mixed" (everything, YCB objects and blobs included, 8d), and
"user" (every mesh of a folder, ``objects_dir``). Parts are poured in layers: each layer spawned on
a jittered grid just above the pile so far, with uniformly random orientations, and settled in a
model of the bin alone (2 ms steps, pyramidal cones: settling needs no grasp-quality friction)
until everything rests, before the next layer drops; parts that bounce out of the bin are left out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from binpick.cell.cell import CellDescription, load_cell
from binpick.robot.parameters import RX60
from sim.calibration import perturb_cell
from sim.config import CalibrationError, PhysicsConfig
from sim.errors import SceneError
from sim.mjcf.builder import CellModelSpec, build_mjcf
from sim.parts import catalogue, meshes
from sim.parts.spec import PartSpec

PILE_TYPES = ("identical_metal", "mixed_metal", "toys", "all_mixed", "user")


@dataclass(frozen=True)
class Pile:
    parts: tuple[PartSpec, ...]
    settle_time_s: float
    dropped_out: tuple[str, ...]


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q)
    return R.reshape(3, 3)


def pile_parts(pile_type: str, n_parts: int, rng: np.random.Generator,
               objects_dir: str | Path | None = None) -> list[PartSpec]:
    """The parts of a pile (unposed)."""
    out: list[PartSpec] = []
    if pile_type == "identical_metal":
        from binpick.cell.parts import load_part

        cad = load_part("piston_rod")
        tol = cad.tolerances.mass_rel_std
        for i in range(n_parts):
            out.append(catalogue.piston_rod(f"piston_rod_{i:02d}", cad, 1.0 + rng.normal(0.0, tol)))
    elif pile_type == "mixed_metal":
        out = [catalogue.metal_blank(f"metal_{i:02d}", rng) for i in range(n_parts)]
    elif pile_type == "toys":
        out = [catalogue.toy(f"toy_{i:02d}", rng, wooden=bool(rng.random() < 0.5)) for i in range(n_parts)]
    elif pile_type == "all_mixed":
        for i in range(n_parts):
            k = int(rng.integers(5))
            name = f"part_{i:02d}"
            if k == 0:
                out.append(catalogue.piston_rod(name))
            elif k == 1:
                out.append(catalogue.metal_blank(name, rng))
            elif k == 2:
                out.append(catalogue.toy(name, rng, wooden=bool(rng.random() < 0.5)))
            elif k == 3:
                out.append(meshes.ycb(name, str(rng.choice(meshes.YCB_BIN_SIZED)), rng))
            else:
                index = int(rng.integers(300))
                for k in range(300):  # a blob whose file is unusable (e.g. NaN vertices) gives way to the next one
                    try:
                        out.append(meshes.blob(name, (index + k) % 300, rng))
                        break
                    except SceneError:
                        continue
    elif pile_type == "user":
        if objects_dir is None:
            raise SceneError("pile type 'user' needs objects_dir")
        files = sorted(p for p in Path(objects_dir).iterdir() if p.suffix.lower() in (".obj", ".stl"))
        if not files:
            raise SceneError(f"no .obj or .stl meshes in {objects_dir}")
        out = [meshes.user_mesh(f"user_{i:02d}", files[i % len(files)], rng) for i in range(n_parts)]
    else:
        raise SceneError(f"unknown pile type {pile_type!r}; choose one of {PILE_TYPES}")
    return out


def bounding_radius_m(part: PartSpec) -> float:
    """Radius of a sphere about the part's centre (``mesh_centre_O``) that holds all of it (m)."""
    centre = meshes.mesh_centre_O(part)
    r = 0.0
    for prim in part.prims:
        half = np.asarray(prim.size, dtype=float)
        if prim.kind == "box":
            extent = float(np.linalg.norm(half))
        elif prim.kind in ("cylinder", "capsule"):
            extent = float(np.hypot(half[0], half[1])) + (half[0] if prim.kind == "capsule" else 0.0)
        else:
            extent = float(half[0])
        r = max(r, float(np.linalg.norm(np.asarray(prim.pos_O, dtype=float) - centre)) + extent)
    for m in part.meshes:
        if m.asset.endswith(".obj"):
            v = meshes.obj_vertices(part.assets[m.asset]) * m.scale
            r = max(r, float(np.linalg.norm(v - centre, axis=1).max()))
    return r if r > 0.0 else 0.05


_LAYER_RISE_M = 0.12  # a part starting higher above its column's floor than this waits for the next layer


def _spawn(parts: list[PartSpec], cell: CellDescription, rng: np.random.Generator,
           base: list[tuple[np.ndarray, float]] = (), max_rise_m: float | None = None
           ) -> tuple[list[PartSpec], list[PartSpec]]:
    """Drop poses on a narrow grid of columns (so the parts heap up in the middle), each part raised
    until its bounding sphere clears the floor, the ``base`` spheres (centre, radius: the pile so
    far) and every part placed before it: nothing starts inside the bin or inside another part.

    A part that would start more than ``max_rise_m`` above its column's floor level is left for a
    later layer. Returns (placed, left)."""
    b = cell.bin
    nx, ny = 3, 3
    hx, hy = 0.25 * b.inner_size_m
    xs, ys = np.linspace(-hx, hx, nx), np.linspace(-hy, hy, ny)
    out, left = [], []
    placed: list[tuple[np.ndarray, float]] = list(base)
    for i, p in enumerate(parts):
        cell_i = i % (nx * ny)
        r = bounding_radius_m(p)
        c = b.floor_centre_W + np.array([xs[cell_i % nx], ys[cell_i // nx], r + 0.005]) + np.r_[rng.uniform(-0.015, 0.015, 2), 0.0]
        z_floor = float(c[2])
        R = random_rotation(rng)  # drawn for every part, placed or not, so the draws do not depend on the layers
        moved = True
        while moved:  # raising past one part may reach another: repeat until clear of all
            moved = False
            for other, r_other in placed:
                gap = r + r_other + 0.003
                dxy = float(np.linalg.norm(c[:2] - other[:2]))
                if dxy < gap and np.linalg.norm(c - other) < gap - 1e-9:
                    c[2] = other[2] + float(np.sqrt(gap * gap - dxy * dxy))
                    moved = True
        if max_rise_m is not None and c[2] - z_floor > max_rise_m and len(placed) > len(base):
            left.append(p)
            continue
        placed.append((c.copy(), r))
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = c - R @ meshes.mesh_centre_O(p)
        out.append(p.with_pose(X))
    return out, left


def settle(parts: list[PartSpec], cell: CellDescription, max_time_s: float = 3.0,
           rest_speed_mps: float = 0.01) -> tuple[list[PartSpec], float]:
    """Drop the parts in a bin-only model until every part moves slower than rest_speed_mps."""
    phys = PhysicsConfig(substeps=1, cycle_s=0.002, cone="pyramidal", impratio=1.0, noslip_iterations=0,
                         solver_iterations=30)
    truth = perturb_cell(cell, CalibrationError(), None)
    xml, assets = build_mjcf(CellModelSpec(cell, truth, RX60, phys, tuple(parts), with_arm=False))
    m = mujoco.MjModel.from_xml_string(xml, assets)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, p.name) for p in parts]
    dofs = np.array([[m.body_dofadr[b] + k for k in range(6)] for b in bodies])
    t = 0.0
    while t < max_time_s:
        for _ in range(25):
            mujoco.mj_step(m, d)
        t = d.time
        v = d.qvel[dofs]
        if t > 0.4 and np.abs(v[:, :3]).max() < rest_speed_mps and np.abs(v[:, 3:]).max() < 20 * rest_speed_mps:
            break
    out = []
    for p, b in zip(parts, bodies):
        X = np.eye(4)
        X[:3, :3] = d.xmat[b].reshape(3, 3)
        X[:3, 3] = d.xpos[b]
        out.append(p.with_pose(X))
    return out, float(t)


def make_pile(pile_type: str, seed: int, n_parts: int = 12, cell: CellDescription | None = None,
              objects_dir: str | Path | None = None) -> Pile:
    """A settled, seeded pile of n_parts in the cell's bin."""
    cell = cell if cell is not None else load_cell()
    rng = np.random.default_rng([seed, 7])
    todo = pile_parts(pile_type, n_parts, rng, objects_dir)
    # Poured in layers, each settled before the next is dropped on it: a part falls at most about its
    # own size, not from a 1.3 m stack of bounding spheres (hard landings pushed parts into others).
    settled: list[PartSpec] = []
    t = 0.0
    while todo:
        base = [(p.X_WO[:3, 3] + p.X_WO[:3, :3] @ meshes.mesh_centre_O(p), bounding_radius_m(p)) for p in settled]
        layer, todo = _spawn(todo, cell, rng, base, max_rise_m=_LAYER_RISE_M)
        settled, t_layer = settle(settled + layer, cell)
        t += t_layer
    inside = [p for p in settled
              if cell.bin.contains_xy(p.X_WO[:3, 3]) and p.X_WO[2, 3] > cell.bin.floor_centre_W[2] - 0.01]
    names = {p.name for p in inside}
    out = tuple(p.name for p in settled if p.name not in names)
    return Pile(tuple(inside), t, out)
