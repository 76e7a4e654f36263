"""Carrying a part held off its centre of mass: a height at which its far end clears the walls, and
whether it still shows in the camera's view of the bin."""
import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.programs.unknown_objects import (arrival_height_m, carry_height_m, hang_below_jaws_m,
                                                         held_part_in_view)
from services.estimation.view import CameraView


def test_carry_height_clears_the_wall_by_the_part_hanging_below_the_jaws():
    c = np.array([0.06, -0.08, 0.0])  # centre of mass 100 mm across the axis: far end ~200 mm away
    assert np.isclose(hang_below_jaws_m(c), 0.2)
    assert np.isclose(carry_height_m(0.17, c, 0.02, 0.5), 0.17 + 0.02 + 0.2)
    assert np.isclose(carry_height_m(0.17, c, 0.02, 0.15), 0.17 + 0.02 + 0.15)  # capped
    assert np.isclose(carry_height_m(0.10, np.zeros(3), 0.02, 0.2), 0.12)  # centred: the clearance alone


def test_a_held_part_shows_in_the_view_while_it_hangs_over_the_bin():
    cell = load_cell()
    view = CameraView(ArmModel(cell))
    box = cell.bin
    top = box.floor_centre_W[2] + box.wall_height_m
    over_bin = box.floor_centre_W + np.array([0.0, 0.0, 0.25])
    assert held_part_in_view(view, over_bin, 0.01)
    # the TCP beside the bin, just outside the view's rectangle: a small part is out of view, one
    # reaching far from the jaws is not; the test's rectangle edge is found by bisection on y
    def seen(y: float, r: float) -> bool:
        return held_part_in_view(view, np.array([box.floor_centre_W[0], y, top + 0.15]), r)
    lo, hi = box.floor_centre_W[1], box.floor_centre_W[1] + 1.0
    assert seen(lo, 0.0) and not seen(hi, 0.0)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if seen(mid, 0.0) else (lo, mid)
    assert not seen(hi + 0.03, 0.01)
    assert seen(hi + 0.03, 0.10)
    # far away over the drop-off, even a long part is out of view
    far = cell.dropoff.floor_centre_W + np.array([0.0, 0.25, 0.22])
    assert not held_part_in_view(view, far, 0.05)


def test_a_level_transfer_arrives_no_lower_than_it_starts():
    assert arrival_height_m(0.22, None, 0.26) == 0.26
    assert arrival_height_m(0.22, None, 0.18) == 0.22
    assert arrival_height_m(0.22, 0.30, 0.26) == 0.30
    assert arrival_height_m(0.22, 0.24, 0.27) == 0.27
