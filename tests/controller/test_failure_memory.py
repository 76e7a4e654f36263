"""The unknown-object program's memory of failed grasp spots (pure logic, known answers)."""
import numpy as np

from services.estimation.programs.unknown_objects import FailureMemory


def _xs(points):
    return sorted(round(float(p[0]), 3) for p in points)


def test_a_failed_spot_is_excluded_until_enough_parts_were_placed():
    m = FailureMemory(radius_m=0.05, memory_picks=2, repeat_limit=3)
    m.fail(np.array([0.30, 0.0, 0.1]))
    assert _xs(m.excluded()) == [0.30]
    m.place()
    assert _xs(m.excluded()) == [0.30]
    m.place()
    assert m.excluded() == []  # two placements since: the pile has changed around it


def test_a_spot_that_failed_repeatedly_stays_excluded_and_nearby_failures_count_for_it():
    m = FailureMemory(radius_m=0.05, memory_picks=1, repeat_limit=2)
    m.fail(np.array([0.30, 0.00, 0.1]))
    m.fail(np.array([0.33, 0.02, 0.1]))  # 36 mm away: the same spot, now failed twice (moved to the newer point)
    m.fail(np.array([0.45, 0.00, 0.1]))  # 120 mm away: a new spot
    assert _xs(m.excluded()) == [0.33, 0.45]
    for _ in range(5):
        m.place()
    assert _xs(m.excluded()) == [0.33]  # the repeated one for the rest of the run, the single one forgotten
