"""A user's folder of meshes: each pile a seeded sample of it, --scale for other units, and every
bad mesh refused with an error that names its file."""
import struct

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from sim.errors import SceneError
from sim.parts import meshes
from sim.piles import check_user_objects, make_pile, pile_parts, sample_files

CELL = load_cell()
BIN_M = float(min(CELL.bin.inner_size_m))


def _cube_obj(size: float) -> str:
    v = [(x, y, z) for x in (0, size) for y in (0, size) for z in (0, size)]
    return "".join(f"v {a} {b} {c}\n" for a, b, c in v)


def _box_stl(size: tuple[float, float, float]) -> bytes:
    """A binary STL box (12 triangles)."""
    sx, sy, sz = size
    c = [(x, y, z) for x in (0, sx) for y in (0, sy) for z in (0, sz)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, cc, d in quads for t in ((a, b, cc), (a, cc, d))]
    out = b"binary stl".ljust(80, b" ") + struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *c[i]) for i in t) + b"\0\0"
    return out


@pytest.fixture
def folder(tmp_path):
    for k in range(6):  # cubes 20..45 mm: each file tells itself by its size
        (tmp_path / f"cube_{k}.obj").write_text(_cube_obj(0.02 + 0.005 * k))
    return tmp_path


def _sizes(parts) -> list[float]:
    return [round(float(np.ptp(meshes.obj_vertices(p.assets[p.meshes[0].asset])[:, 0])), 4) for p in parts]


def test_two_seeds_draw_different_piles_and_one_seed_the_same(folder):
    a = pile_parts("user", 3, np.random.default_rng([1, 7]), folder, max_size_m=BIN_M)
    b = pile_parts("user", 3, np.random.default_rng([2, 7]), folder, max_size_m=BIN_M)
    again = pile_parts("user", 3, np.random.default_rng([1, 7]), folder, max_size_m=BIN_M)
    assert _sizes(a) == _sizes(again)
    assert _sizes(a) != _sizes(b)
    # not the first n files of the folder, whatever the seed
    assert any(_sizes(pile_parts("user", 3, np.random.default_rng([s, 7]), folder)) != [0.02, 0.025, 0.03] for s in range(3))


def test_a_sample_takes_every_file_once_before_any_twice(folder):
    files = sorted(folder.iterdir())
    drawn = sample_files(files, 8, np.random.default_rng(0))
    assert sorted(drawn[:6]) == files and len(drawn) == 8


def test_settled_user_piles_of_two_seeds_differ(folder):
    a = make_pile("user", seed=1, n_parts=2, cell=CELL, objects_dir=folder)
    b = make_pile("user", seed=2, n_parts=2, cell=CELL, objects_dir=folder)
    assert len(a.parts) == 2 and all(p.kind == "user" for p in a.parts)
    assert _sizes(a.parts) != _sizes(b.parts)


def test_scale_takes_a_mesh_in_millimetres(tmp_path):
    (tmp_path / "box_mm.stl").write_bytes(_box_stl((40.0, 30.0, 20.0)))
    with pytest.raises(SceneError, match=r"box_mm\.stl.*larger than the bin.*--scale 0\.001"):
        check_user_objects(tmp_path, 1.0, BIN_M)
    (part,) = pile_parts("user", 1, np.random.default_rng(0), tmp_path, objects_scale=0.001, max_size_m=BIN_M)
    v = meshes.obj_vertices(part.assets[part.meshes[0].asset]) * part.meshes[0].scale
    np.testing.assert_allclose(np.ptp(v, axis=0), [0.04, 0.03, 0.02], atol=1e-6)


@pytest.mark.parametrize("name, content, message", [
    ("empty.obj", "# nothing here\n", r"empty\.obj: OBJ file has no vertices"),
    ("empty.stl", b"", r"empty\.stl: STL file has no vertices"),
    ("nan.obj", _cube_obj(0.03) + "v nan 0 0\n", r"nan\.obj: OBJ file has 1 vertices that are not finite"),
    ("flat.obj", "v 0 0 0\nv 0.03 0 0\nv 0 0.03 0\nv 0.03 0.03 0\n", r"flat\.obj: mesh has no volume"),
    ("huge.obj", _cube_obj(0.3), r"huge\.obj: mesh is 0\.520 m across.*larger than the bin"),
    ("tiny.obj", _cube_obj(0.002), r"tiny\.obj: mesh is 3\.46 mm across.*smaller than 5 mm"),
])
def test_each_bad_mesh_is_refused_by_name(tmp_path, name, content, message):
    (tmp_path / "good.obj").write_text(_cube_obj(0.03))
    path = tmp_path / name
    path.write_bytes(content) if isinstance(content, bytes) else path.write_text(content)
    with pytest.raises(SceneError, match=message):
        check_user_objects(tmp_path, 1.0, BIN_M)
    with pytest.raises(SceneError, match=message):  # and a pile that draws it says the same
        make_pile("user", seed=0, n_parts=2, cell=CELL, objects_dir=tmp_path)


def test_a_folder_without_meshes_and_a_bad_scale_are_refused(tmp_path):
    with pytest.raises(SceneError, match="no .obj or .stl meshes"):
        check_user_objects(tmp_path)
    (tmp_path / "good.obj").write_text(_cube_obj(0.03))
    with pytest.raises(SceneError, match="scale must be a positive number"):
        check_user_objects(tmp_path, scale=0.0)
