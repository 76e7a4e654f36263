"""Seeded piles: reproducible, settled inside the bin, one of each Fig. 8 type, and a user's meshes."""

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from sim.errors import SceneError
from sim.piles import make_pile

CELL = load_cell()


@pytest.mark.parametrize("kind", ["identical_metal", "mixed_metal", "toys", "all_mixed"])
def test_pile_settles_inside_the_bin(kind):
    pile = make_pile(kind, seed=3, n_parts=6, cell=CELL)
    assert len(pile.parts) + len(pile.dropped_out) == 6
    assert len(pile.parts) >= 5
    floor_z = CELL.bin.floor_centre_W[2]
    for p in pile.parts:
        assert CELL.bin.contains_xy(p.X_WO[:3, 3])
        assert floor_z - 0.01 < p.X_WO[2, 3] < floor_z + 0.2
    if kind == "identical_metal":
        assert {p.kind for p in pile.parts} == {"piston_rod"}


def test_same_seed_same_pile_other_seed_other_pile():
    a = make_pile("mixed_metal", seed=5, n_parts=5, cell=CELL)
    b = make_pile("mixed_metal", seed=5, n_parts=5, cell=CELL)
    c = make_pile("mixed_metal", seed=6, n_parts=5, cell=CELL)
    for p, q in zip(a.parts, b.parts):
        np.testing.assert_array_equal(p.X_WO, q.X_WO)
    assert not all(np.allclose(p.X_WO, q.X_WO) for p, q in zip(a.parts, c.parts))


def test_user_folder_of_meshes(tmp_path):
    # A 4 cm tetrahedron-ish wedge as OBJ.
    v = np.array([[0, 0, 0], [0.04, 0, 0], [0, 0.04, 0], [0, 0, 0.03], [0.04, 0.04, 0.03]])
    faces = [(1, 3, 2), (1, 2, 4), (2, 5, 4), (2, 3, 5), (3, 1, 4), (3, 4, 5)]
    text = "".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {a} {b} {c}\n" for a, b, c in faces)
    (tmp_path / "wedge.obj").write_text(text)
    pile = make_pile("user", seed=1, n_parts=3, cell=CELL, objects_dir=tmp_path)
    assert len(pile.parts) == 3 and all(p.kind == "user" for p in pile.parts)
    with pytest.raises(SceneError):
        make_pile("user", seed=1, n_parts=3, cell=CELL, objects_dir=None)
