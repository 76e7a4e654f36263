"""The clearing definitions on hand-built scenes: removed, spilled, left, fits the jaws, and the
narrowest hull width they rest on."""
import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from binpick.geometry.transforms import make_X
from experiments.clearing import (bootstrap_ratio_ci95, finish_category, jaw_opening_m, judge_round, part_widths_m,
                                  pool_rounds)
from experiments.evaluator import GraspEvaluator
from sim.parts import catalogue
from sim.parts.geometry import narrowest_width_m
from sim.parts.primitives import rot_z

CELL = load_cell()
OPENING_M = jaw_opening_m(load_gripper())


def _X(p):
    return make_X(np.eye(3), np.asarray(p, dtype=float))


def _random_R(seed):
    return np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))[0]


def test_the_usable_opening_is_the_open_jaws_gap():
    assert OPENING_M == pytest.approx(0.080)


def test_narrowest_width_of_a_turned_box_is_its_thinnest_side():
    corners = np.array([[x, y, z] for x in (0, 0.10) for y in (0, 0.05) for z in (0, 0.02)])
    assert narrowest_width_m(corners @ _random_R(1).T) == pytest.approx(0.02, abs=1e-9)


def test_narrowest_width_of_a_tetrahedron_is_between_two_edges():
    # A regular tetrahedron of edge a: height over a face a*sqrt(2/3), but a/sqrt(2) between
    # opposite edges; measuring only facet-vertex pairs would give the height.
    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float) * 0.02
    a = float(np.linalg.norm(v[0] - v[1]))
    assert narrowest_width_m(v @ _random_R(2).T) == pytest.approx(a / np.sqrt(2.0), rel=1e-9)


def test_widths_of_catalogue_parts_come_from_their_collision_shapes():
    widths = part_widths_m([catalogue.box("plate", (0.09, 0.06, 0.012), 7850.0, "metal_blank"),
                            catalogue.cylinder("bar", 0.015, 0.08, 7850.0, "metal_blank")])
    assert widths["plate"] == pytest.approx(0.012, abs=1e-9)
    assert widths["bar"] == pytest.approx(0.030, rel=2e-3)  # a 64-gon across its flats


def _scene():
    """Five parts in the bin: a and b carried over in one grasp, c knocked over the wall onto the
    floor, d too wide for the jaws (a 90 mm cube) and left, e (fits) left."""
    b0, d0 = CELL.bin.floor_centre_W, CELL.dropoff.floor_centre_W
    parts = {"a": catalogue.box("a", (0.04, 0.03, 0.02), 650.0, "toy_wood"),
             "b": catalogue.box("b", (0.05, 0.03, 0.02), 650.0, "toy_wood"),
             "c": catalogue.cylinder("c", 0.01, 0.06, 7850.0, "metal_blank"),
             "d": catalogue.box("d", (0.09, 0.09, 0.09), 650.0, "toy_wood"),
             "e": catalogue.box("e", (0.03, 0.03, 0.03), 1050.0, "toy_plastic")}
    start = {n: _X(b0 + [-0.1 + 0.05 * k, 0.0, 0.03]) for k, n in enumerate(parts)}
    end = dict(start, a=_X(d0 + [-0.03, 0.0, 0.02]), b=_X(d0 + [0.03, 0.0, 0.02]),
               c=_X([b0[0], b0[1] - 0.5 * CELL.bin.inner_size_m[1] - 0.15, 0.01]))
    return parts, start, end


def test_evaluator_judges_two_removed_in_one_grasp_a_spill_and_a_part_too_wide():
    parts, start, end = _scene()
    ev = GraspEvaluator(CELL.bin, CELL.dropoff)
    ev.kinds = {n: p.kind for n, p in parts.items()}
    ev.observe_parts(0, start)
    ev.observe_events(0, [("attempt", "start", "")])
    ev.observe_events(10**9, [("attempt", "end", "placed")])
    ev.observe_parts(2 * 10**9, end)
    c = ev.clearing(part_widths_m(parts.values()), OPENING_M)
    assert ev.summary()["successes"] == 1 and ev.summary()["attempts"] == 1  # one grasp ...
    assert c.removed == ("a", "b")                                            # ... two parts removed
    assert c.spilled == ("c",)
    assert c.left == ("d", "e")
    assert c.fits == {"a": True, "b": True, "c": True, "d": False, "e": True}
    s = pool_rounds([c], OPENING_M)
    assert (s["parts_at_start"], s["parts_removed"], s["spills"], s["parts_left"]) == (5, 2, 1, 2)
    assert s["declutter_rate"] == pytest.approx(2 / 5)
    assert s["declutter_rate_graspable"] == pytest.approx(2 / 4)  # d does not fit the jaws
    assert s["parts_left_by_kind"] == {"toy_plastic": 1, "toy_wood": 1}
    assert s["jaw_opening_mm"] == 80.0
    assert c.to_dict()["too_wide"] == {"d": 90.0}


def test_a_part_in_the_dropoff_at_the_start_is_not_in_the_round():
    c = judge_round(["a", "b"], in_bin_at_end=["b"], in_dropoff_at_end=["a", "z"],
                    widths_m={"a": 0.02, "b": 0.02}, opening_m=OPENING_M, kinds={})
    assert (c.start, c.removed, c.left, c.spilled) == (("a", "b"), ("a",), ("b",), ())


def test_pooled_rates_and_their_bootstrap_interval():
    parts, start, end = _scene()
    widths = part_widths_m(parts.values())
    cleared = judge_round(list(start), [], list(start), widths, OPENING_M, {})
    untouched = judge_round(list(start), list(start), [], widths, OPENING_M, {})
    s = pool_rounds([cleared, untouched, cleared], OPENING_M)
    assert s["declutter_rate"] == pytest.approx(10 / 15)
    assert s["rounds_cleared"] == 2
    lo, hi = s["declutter_rate_ci95"]
    assert 0.0 <= lo < 10 / 15 < hi <= 1.0
    assert bootstrap_ratio_ci95(np.array([3, 3]), np.array([5, 5])) == pytest.approx((0.6, 0.6))


def test_a_round_that_emptied_the_bin_ended_so_whatever_vision_said():
    assert finish_category("no graspable part (no valid pose: no hypothesis passed)", bin_empty=True) == "bin empty"
    assert finish_category("no graspable part (no valid pose: no hypothesis passed)", bin_empty=False) == "no graspable part"
    assert finish_category("stopped after 2 failed attempts in a row", bin_empty=False) == "stopped after 2 failed attempts in a row"


def test_box_turned_about_z_keeps_its_width():
    corners = np.array([[x, y, z] for x in (-0.03, 0.03) for y in (-0.01, 0.01) for z in (-0.04, 0.04)])
    assert narrowest_width_m(corners @ rot_z(0.3).T) == pytest.approx(0.02, abs=1e-9)
