"""Seeded piles like the paper's Fig. 8, dropped into the bin and settled.

Pile types: "identical_metal" (piston rods, Fig. 8a), "mixed_metal" (metal blanks, 8b), "toys"
(plastic and wooden toys, 8c), "all_mixed" (everything, YCB objects and blobs included, 8d), "blobs"
(random meshes only) and "user" (a seeded sample of the meshes of a folder, ``objects_dir``). A
third of the random meshes is held out (``heldout_blobs.txt``): piles take blobs from the other two
thirds unless ``blob_set="holdout"`` asks for the held-out ones only. Parts are poured in layers: each layer spawned on
a jittered grid just above the pile so far, with uniformly random orientations, and settled in a
model of the bin alone (2 ms steps, pyramidal cones: settling needs no grasp-quality friction)
until everything rests, before the next layer drops; parts that bounce out of the bin are left out.
Or ``arrangement="packed"``: each part stood upright (its longest axis vertical, a random turn
about it) at a random free spot of the bin floor, side by side, and settled (VGN's packed scenes).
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
from sim.parts.geometry import collision_points_O
from sim.parts.spec import PartSpec

PILE_TYPES = ("identical_metal", "mixed_metal", "toys", "all_mixed", "blobs", "user")
BLOB_SETS = ("tuning", "holdout")
ARRANGEMENTS = ("pile", "packed")
N_BLOBS = 300
HELDOUT_BLOBS_FILE = Path(__file__).resolve().parent / "parts" / "heldout_blobs.txt"


def heldout_blobs() -> tuple[int, ...]:
    """The held-out random meshes' indices, as the committed list says."""
    rows = [ln.strip() for ln in HELDOUT_BLOBS_FILE.read_text().splitlines()]
    return tuple(sorted(int(r) for r in rows if r and not r.startswith("#")))


def blob_pool(blob_set: str = "tuning") -> tuple[int, ...]:
    """Indices of the random meshes a pile may take: the held-out third, or the other two thirds."""
    held = set(heldout_blobs())
    if blob_set == "holdout":
        return tuple(sorted(held))
    if blob_set == "tuning":
        return tuple(i for i in range(N_BLOBS) if i not in held)
    raise SceneError(f"unknown blob set {blob_set!r}; choose one of {BLOB_SETS}")


def _blob_from(pool: tuple[int, ...], name: str, k0: int, rng: np.random.Generator) -> PartSpec:
    """Blob ``pool[k0]``; one whose file is unusable (e.g. NaN vertices) gives way to the next in the pool."""
    for k in range(len(pool)):
        try:
            return meshes.blob(name, pool[(k0 + k) % len(pool)], rng)
        except SceneError:
            continue
    raise SceneError(f"none of the {len(pool)} random meshes of the pool is usable")


def user_files(objects_dir: str | Path) -> list[Path]:
    """The .obj and .stl files of a folder, sorted by name."""
    folder = Path(objects_dir)
    if not folder.is_dir():
        raise SceneError(f"objects folder {folder} is not a folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".obj", ".stl") and p.is_file())
    if not files:
        raise SceneError(f"no .obj or .stl meshes in {folder}")
    return files


def check_user_objects(objects_dir: str | Path, scale: float = 1.0, max_size_m: float | None = None) -> list[Path]:
    """Every mesh of the folder read and checked as a pile would take it (a SceneError names the
    first bad file), so a run fails before its first pile rather than at the pile that draws it."""
    files = user_files(objects_dir)
    rng = np.random.default_rng(0)
    for f in files:
        meshes.user_mesh("check", f, rng, scale=scale, max_size_m=max_size_m)
    return files


def sample_files(files: list[Path], n: int, rng: np.random.Generator) -> list[Path]:
    """n files drawn without replacement (a fresh shuffle of all of them for every len(files) drawn)."""
    order: list[int] = []
    while len(order) < n:
        order += [int(i) for i in rng.permutation(len(files))]
    return [files[i] for i in order[:n]]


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
               objects_dir: str | Path | None = None, objects_scale: float = 1.0,
               blob_set: str = "tuning", max_size_m: float | None = None) -> list[PartSpec]:
    """The parts of a pile (unposed). ``objects_scale``: metres per unit of a user's meshes;
    ``max_size_m``: a user's mesh larger than this is refused (the bin's shorter inner side)."""
    out: list[PartSpec] = []
    pool = blob_pool(blob_set)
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
                out.append(_blob_from(pool, name, int(rng.integers(len(pool))), rng))
    elif pile_type == "blobs":
        picks = rng.choice(len(pool), size=n_parts, replace=n_parts > len(pool))
        out = [_blob_from(pool, f"blob_{i:02d}", int(k), rng) for i, k in enumerate(picks)]
    elif pile_type == "user":
        if objects_dir is None:
            raise SceneError("pile type 'user' needs objects_dir")
        files = sample_files(user_files(objects_dir), n_parts, rng)
        out = [meshes.user_mesh(f"user_{i:02d}", f, rng, scale=objects_scale, max_size_m=max_size_m)
               for i, f in enumerate(files)]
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
              objects_dir: str | Path | None = None, objects_scale: float = 1.0,
              blob_set: str = "tuning", arrangement: str = "pile") -> Pile:
    """A settled, seeded pile of n_parts in the cell's bin (``arrangement``: poured as a "pile",
    or stood upright side by side, "packed")."""
    cell = cell if cell is not None else load_cell()
    if arrangement not in ARRANGEMENTS:
        raise SceneError(f"unknown arrangement {arrangement!r}; choose one of {ARRANGEMENTS}")
    rng = np.random.default_rng([seed, 7])
    todo = pile_parts(pile_type, n_parts, rng, objects_dir, objects_scale, blob_set,
                      max_size_m=float(min(cell.bin.inner_size_m)))
    t = 0.0
    not_placed: list[str] = []
    if arrangement == "packed":
        placed, not_placed = _stand_side_by_side(todo, cell, rng)
        settled, t = settle(placed, cell)
    else:
        # Poured in layers, each settled before the next is dropped on it: a part falls at most about its
        # own size, not from a 1.3 m stack of bounding spheres (hard landings pushed parts into others).
        settled = []
        while todo:
            base = [(p.X_WO[:3, 3] + p.X_WO[:3, :3] @ meshes.mesh_centre_O(p), bounding_radius_m(p)) for p in settled]
            layer, todo = _spawn(todo, cell, rng, base, max_rise_m=_LAYER_RISE_M)
            settled, t_layer = settle(settled + layer, cell)
            t += t_layer
    inside = [p for p in settled
              if cell.bin.contains_xy(p.X_WO[:3, 3]) and p.X_WO[2, 3] > cell.bin.floor_centre_W[2] - 0.01]
    names = {p.name for p in inside}
    out = tuple(p.name for p in settled if p.name not in names) + tuple(not_placed)
    return Pile(tuple(inside), t, out)


_PACKED_GAP_M = 0.005  # between the footprints of parts stood side by side, and from the walls
_PACKED_TRIES = 400


def upright_rotation(points_O: np.ndarray, yaw_rad: float) -> np.ndarray:
    """R_WO standing the part on end: its longest principal axis (of the collision points) along
    z_W, turned by ``yaw_rad`` about it."""
    c = points_O - points_O.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    R_OP = vecs[:, [0, 1, 2]]  # ascending spread: column 2 is the longest axis
    if np.linalg.det(R_OP) < 0.0:
        R_OP[:, 0] = -R_OP[:, 0]
    cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
    R_WP = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return R_WP @ R_OP.T


def _stand_side_by_side(parts: list[PartSpec], cell: CellDescription, rng: np.random.Generator
                        ) -> tuple[list[PartSpec], list[str]]:
    """Each part stood upright at a uniformly random spot of the bin floor where its footprint
    (a circle about its axis) keeps clear of the walls and of the parts placed before it. A part
    with no such spot in _PACKED_TRIES draws is left out. Returns (placed, names left out)."""
    b = cell.bin
    half = 0.5 * np.asarray(b.inner_size_m, dtype=float)
    taken: list[tuple[np.ndarray, float]] = []
    out, left = [], []
    for p in parts:
        pts = collision_points_O(p)
        R = upright_rotation(pts, float(rng.uniform(-np.pi, np.pi)))
        q = pts @ R.T  # in W's axes, about O
        mid_xy = 0.5 * (q[:, :2].min(axis=0) + q[:, :2].max(axis=0))
        r = float(np.linalg.norm(q[:, :2] - mid_xy, axis=1).max())
        room = half - r - _PACKED_GAP_M
        spot = None
        if np.all(room > 0.0):
            for _ in range(_PACKED_TRIES):
                xy = rng.uniform(-room, room)
                if all(np.linalg.norm(xy - o) >= r + r_o + _PACKED_GAP_M for o, r_o in taken):
                    spot = xy
                    break
        if spot is None:
            left.append(p.name)
            continue
        taken.append((spot, r))
        X = np.eye(4)
        X[:3, :3] = R
        X[:2, 3] = b.floor_centre_W[:2] + spot - mid_xy
        X[2, 3] = b.floor_centre_W[2] + 0.002 - float(q[:, 2].min())
        out.append(p.with_pose(X))
    return out, left
