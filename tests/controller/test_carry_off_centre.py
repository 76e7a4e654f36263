"""Carrying a part held off its centre of mass: a height at which its far end clears the walls, and
the height a level transfer arrives at."""
import numpy as np

from services.estimation.programs.unknown_objects import arrival_height_m, carry_height_m, hang_below_jaws_m


def test_carry_height_clears_the_wall_by_the_part_hanging_below_the_jaws():
    c = np.array([0.06, -0.08, 0.0])  # centre of mass 100 mm across the axis: far end ~200 mm away
    assert np.isclose(hang_below_jaws_m(c), 0.2)
    assert np.isclose(carry_height_m(0.17, c, 0.02, 0.5), 0.17 + 0.02 + 0.2)
    assert np.isclose(carry_height_m(0.17, c, 0.02, 0.15), 0.17 + 0.02 + 0.15)  # capped
    assert np.isclose(carry_height_m(0.10, np.zeros(3), 0.02, 0.2), 0.12)  # centred: the clearance alone


def test_a_level_transfer_arrives_no_lower_than_it_starts():
    assert arrival_height_m(0.22, None, 0.26) == 0.26
    assert arrival_height_m(0.22, None, 0.18) == 0.22
    assert arrival_height_m(0.22, 0.30, 0.26) == 0.30
    assert arrival_height_m(0.22, 0.24, 0.27) == 0.27
