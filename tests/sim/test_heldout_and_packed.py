"""The held-out third of the random meshes stays out of every default pile; packed scenes stand
their parts upright side by side."""
import numpy as np
import pytest

from binpick.cell.cell import load_cell
from sim import piles
from sim.parts import meshes
from sim.parts.geometry import collision_points_O

CELL = load_cell()


def test_the_heldout_list_is_a_third_of_the_random_meshes():
    held = piles.heldout_blobs()
    assert len(held) == len(set(held)) == piles.N_BLOBS // 3
    assert all(0 <= i < piles.N_BLOBS for i in held)
    assert set(piles.blob_pool("holdout")) == set(held)
    assert set(piles.blob_pool("tuning")) == set(range(piles.N_BLOBS)) - set(held)


@pytest.fixture
def blob_spy(monkeypatch):
    taken: list[int] = []
    real = meshes.blob

    def spy(name, index, rng, *a, **kw):
        taken.append(index)
        return real(name, index, rng, *a, **kw)

    monkeypatch.setattr(meshes, "blob", spy)
    return taken


@pytest.mark.parametrize("pile_type", ["all_mixed", "blobs"])
def test_heldout_meshes_never_appear_in_a_default_pile(blob_spy, pile_type):
    for seed in range(60):
        piles.pile_parts(pile_type, 12, np.random.default_rng([seed, 7]))
    assert len(set(blob_spy)) > 50  # the piles did take many random meshes ...
    assert not set(blob_spy) & set(piles.heldout_blobs())  # ... none of them held out


def test_holdout_piles_take_only_heldout_meshes(blob_spy):
    for seed in range(10):
        piles.pile_parts("blobs", 12, np.random.default_rng([seed, 7]), blob_set="holdout")
    assert set(blob_spy) <= set(piles.heldout_blobs()) and len(set(blob_spy)) > 30


def test_upright_rotation_stands_the_longest_axis_along_z():
    pts = np.array([[x, y, z] for x in (-0.08, 0.08) for y in (-0.01, 0.01) for z in (-0.02, 0.02)])
    R = piles.upright_rotation(pts, 0.7)
    q = pts @ R.T
    np.testing.assert_allclose(np.ptp(q[:, 2]), 0.16, atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_packed_parts_stand_apart_inside_the_bin():
    parts = piles.pile_parts("all_mixed", 5, np.random.default_rng([3, 7]))
    placed, left = piles._stand_side_by_side(parts, CELL, np.random.default_rng(0))
    assert len(placed) == 5 and not left
    half = 0.5 * np.asarray(CELL.bin.inner_size_m)
    rings = []
    for p in placed:
        w = collision_points_O(p) @ p.X_WO[:3, :3].T + p.X_WO[:3, 3]
        assert np.all(np.abs(w[:, :2] - CELL.bin.floor_centre_W[:2]) <= half)  # inside the walls
        assert w[:, 2].min() == pytest.approx(CELL.bin.floor_centre_W[2] + 0.002)  # standing on the floor
        mid = 0.5 * (w[:, :2].min(axis=0) + w[:, :2].max(axis=0))
        rings.append((mid, float(np.linalg.norm(w[:, :2] - mid, axis=1).max())))
    for i in range(len(rings)):
        for j in range(i):
            assert np.linalg.norm(rings[i][0] - rings[j][0]) >= rings[i][1] + rings[j][1]  # footprints apart
