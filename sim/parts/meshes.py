"""Mesh parts: YCB objects (surface mesh for depth, convex hulls for contacts), procedural blobs
(their convex hull), and a user's folder of meshes. Masses from densities (YCB: from the published
mass spread uniformly over the hulls)."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from sim.errors import SceneError
from sim.parts.spec import MeshGeom, PartSpec

# The meshes ship with the repository (sim/assets/objects, with their licences); an environment
# variable may point at another folder of the same layout.
OBJECTS_DIR = Path(os.environ.get("BINPICK_OBJECTS_DIR") or Path(__file__).resolve().parents[1] / "assets" / "objects")

# Published YCB masses (kg); master_chef_can as the source scales it (0.7).
YCB_MASS_KG = {
    "banana": 0.066, "cracker_box": 0.411, "foam_brick": 0.028, "gelatin_box": 0.097,
    "master_chef_can": 0.404, "mustard_bottle": 0.603, "potted_meat_can": 0.370,
    "power_drill": 0.895, "scissors": 0.082, "tomato_soup_can": 0.349,
}
# Objects that fit the cell's bin (the others are larger than a third of it).
YCB_BIN_SIZED = ("banana", "foam_brick", "gelatin_box", "potted_meat_can", "scissors", "tomato_soup_can")
BLOB_SCALE = 0.015
BLOB_MASS_KG = 0.1


def read_mesh_file(path: Path) -> bytes:
    """The bytes of a mesh file; a missing or unreadable one is a SceneError naming it."""
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise SceneError(f"cannot read mesh {path}: {e.strerror or e} (object folder {OBJECTS_DIR}; "
                         "BINPICK_OBJECTS_DIR chooses another)") from e


def obj_vertices(data: bytes) -> np.ndarray:
    """(N, 3) vertices of an OBJ file's text; a file with no vertex, or a NaN or infinite one, is refused.

    Read-only: the text of a part is parsed once and its vertices shared (a pile asks for them again
    for every part, layer and settling pass)."""
    return _obj_vertices(bytes(data))


@lru_cache(maxsize=1024)
def _obj_vertices(data: bytes) -> np.ndarray:
    rows = [ln.split()[1:4] for ln in data.decode("utf-8", "replace").splitlines() if ln.startswith("v ")]
    if not rows:
        raise SceneError("OBJ file has no vertices")
    v = np.array(rows, dtype=float)
    if not np.all(np.isfinite(v)):
        raise SceneError(f"OBJ file has {int((~np.isfinite(v)).any(axis=1).sum())} vertices that are not finite numbers")
    v.flags.writeable = False
    return v


def hull_obj(vertices: np.ndarray) -> bytes:
    """The convex hull of ``vertices`` as OBJ text, faces wound outwards: what MuJoCo collides with,
    so that what the camera sees is what the jaws touch."""
    hull = ConvexHull(vertices)
    centre = vertices[hull.vertices].mean(axis=0)
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices[hull.vertices]]
    index = np.zeros(len(vertices), dtype=np.int64)
    index[hull.vertices] = np.arange(1, len(hull.vertices) + 1)  # OBJ numbers the hull's vertices from 1
    tris = hull.simplices.copy()
    a, b, c = vertices[tris[:, 0]], vertices[tris[:, 1]], vertices[tris[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - centre) < 0  # all faces at once
    tris[inward] = tris[inward][:, [0, 2, 1]]
    lines += [f"f {i} {j} {k}" for i, j, k in index[tris].tolist()]
    return ("\n".join(lines) + "\n").encode()


def hull_volume_m3(vertices: np.ndarray) -> float:
    return float(ConvexHull(vertices).volume)


def _colour(rng: np.random.Generator) -> tuple[float, float, float, float]:
    return (float(rng.uniform(0.3, 0.95)), float(rng.uniform(0.3, 0.95)), float(rng.uniform(0.3, 0.95)), 1.0)


def ycb(name: str, obj: str, rng: np.random.Generator, root: Path = OBJECTS_DIR) -> PartSpec:
    folder = root / "ycb" / obj
    hulls = sorted((folder / "collision").glob("hull_*.obj"))
    if not hulls:
        raise SceneError(f"YCB object {obj!r} has no convex hulls in {folder / 'collision'}")
    assets = {f"{name}_visual.obj": read_mesh_file(folder / "visual.obj")}
    meshes = [MeshGeom(f"{name}_visual.obj", 1.0, "visual")]
    vol = 0.0
    for k, h in enumerate(hulls):
        data = read_mesh_file(h)
        assets[f"{name}_hull{k}.obj"] = data
        meshes.append(MeshGeom(f"{name}_hull{k}.obj", 1.0, "collision"))
        vol += hull_volume_m3(obj_vertices(data))
    return PartSpec(name, "ycb", YCB_MASS_KG[obj] / vol, meshes=tuple(meshes), assets=assets, rgba=_colour(rng))


def blob(name: str, index: int, rng: np.random.Generator, root: Path = OBJECTS_DIR) -> PartSpec:
    """Procedural blob ``index``: contacts and rendering both use its convex hull (a blob's mesh is
    concave, and MuJoCo would collide with the hull while the camera saw the mesh)."""
    path = root / "random" / f"{index:03d}" / f"{index:03d}.obj"
    vertices = obj_vertices(read_mesh_file(path))
    vol = hull_volume_m3(vertices * BLOB_SCALE)
    return PartSpec(name, "blob", BLOB_MASS_KG / vol, meshes=(MeshGeom(f"{name}.obj", BLOB_SCALE, "both"),),
                    assets={f"{name}.obj": hull_obj(vertices)}, rgba=_colour(rng))


USER_MIN_SIZE_M = 0.005  # a user's mesh smaller than this (its largest dimension) is refused: no grasp, likely in the wrong unit


def stl_vertices(data: bytes) -> np.ndarray:
    """(N, 3) vertices of an STL file, binary or ASCII; one with none, or a NaN or infinite one, is refused."""
    if len(data) >= 84:
        n = int(np.frombuffer(data[80:84], dtype="<u4")[0])
        if len(data) == 84 + 50 * n:  # binary: 80-byte header, count, 50 bytes per triangle
            rec = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n)
            v = rec["v"].reshape(-1, 3).astype(float)
            return _checked_vertices(v, "STL")
    rows = [ln.split()[1:4] for ln in data.decode("utf-8", "replace").splitlines() if ln.strip().startswith("vertex")]
    try:
        v = np.array(rows, dtype=float).reshape(-1, 3)
    except ValueError as e:
        raise SceneError(f"STL file has an unreadable vertex ({e})") from e
    return _checked_vertices(v, "STL")


def _checked_vertices(v: np.ndarray, what: str) -> np.ndarray:
    if len(v) == 0:
        raise SceneError(f"{what} file has no vertices")
    if not np.all(np.isfinite(v)):
        raise SceneError(f"{what} file has {int((~np.isfinite(v)).any(axis=1).sum())} vertices that are not finite numbers")
    return v


def user_mesh(name: str, path: Path, rng: np.random.Generator, density_kg_m3: float = 700.0,
              scale: float = 1.0, max_size_m: float | None = None) -> PartSpec:
    """A user's mesh (OBJ or STL; ``scale`` metres per file unit): contacts and rendering both use
    its convex hull, so that what the camera sees is what the jaws touch.

    A file that cannot be read, has no vertices, a vertex that is not a finite number, no volume,
    is smaller than 5 mm, or (with ``max_size_m``, the bin's shorter inner side) larger than the
    bin, is a SceneError that names it; the size checks say the size in metres after ``scale``."""
    path = Path(path)
    if not (np.isfinite(scale) and scale > 0.0):
        raise SceneError(f"mesh scale must be a positive number, not {scale}")
    data = read_mesh_file(path)
    try:
        v = stl_vertices(data) if path.suffix.lower() == ".stl" else obj_vertices(data)
        v_m = v * scale
        try:
            hull = ConvexHull(v_m)
        except (QhullError, ValueError) as e:  # flat, or fewer than 4 points
            raise SceneError(f"mesh has no volume ({len(v)} vertices, all in one plane or line)") from e
        corners = v_m[hull.vertices]
        size_m = float(np.max(np.linalg.norm(corners[:, None, :] - corners[None, :, :], axis=2)))
        if size_m < USER_MIN_SIZE_M:
            raise SceneError(f"mesh is {size_m * 1000:.2f} mm across at scale {scale:g}, smaller than "
                             f"{USER_MIN_SIZE_M * 1000:.0f} mm (a mesh in other units than metres needs --scale)")
        if max_size_m is not None and size_m > max_size_m:
            raise SceneError(f"mesh is {size_m:.3f} m across at scale {scale:g}, larger than the bin "
                             f"({max_size_m:.3f} m; a mesh in millimetres needs --scale 0.001)")
    except SceneError as e:
        raise SceneError(f"{path}: {e}") from None
    return PartSpec(name, "user", density_kg_m3, meshes=(MeshGeom(f"{name}.obj", scale, "both"),),
                    assets={f"{name}.obj": hull_obj(v)}, rgba=_colour(rng))


def mesh_centre_O(spec: PartSpec) -> np.ndarray:
    """Centre of the bounding box of a mesh part's OBJ vertices in O (m); zero for primitive parts."""
    pts = []
    for m in spec.meshes:
        if m.asset.endswith(".obj"):
            pts.append(obj_vertices(spec.assets[m.asset]) * m.scale)
    if not pts:
        return np.zeros(3)
    v = np.concatenate(pts)
    return 0.5 * (v.min(axis=0) + v.max(axis=0))
