"""Carrying a part held off its centre of mass: lower joint limits for one pulling hard about the
jaws, and a height at which its far end clears the walls."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from services.estimation.motion import JointLimits
from services.estimation.programs.unknown_objects import gentle_limits



def _limits() -> JointLimits:
    six = np.ones(6)
    return JointLimits(-3 * six, 3 * six, 2.0 * six, 8.0 * six, 40.0 * six)


def test_below_the_reference_or_off_the_limits_are_unchanged():
    lim = _limits()
    assert gentle_limits(lim, 0.2, 0.25, 0.3) is lim
    assert gentle_limits(lim, 0.25, 0.25, 0.3) is lim
    assert gentle_limits(lim, 5.0, 0.0, 0.3) is lim


def test_twice_the_reference_halves_acceleration_and_jerk():
    lim = _limits()
    out = gentle_limits(lim, 0.5, 0.25, 0.3)
    assert np.allclose(out.acceleration_rad_s2, 4.0)
    assert np.allclose(out.jerk_rad_s3, 20.0)
    assert np.allclose(out.velocity_rad_s, 2.0 * np.sqrt(0.5))
    assert np.array_equal(out.lower_rad, lim.lower_rad) and np.array_equal(out.upper_rad, lim.upper_rad)


def test_the_scale_never_falls_below_its_floor():
    out = gentle_limits(_limits(), 10.0, 0.25, 0.3)
    assert np.allclose(out.acceleration_rad_s2, 8.0 * 0.3)
    assert np.allclose(out.velocity_rad_s, 2.0 * np.sqrt(0.3))


@settings(max_examples=50, deadline=None)
@given(st.floats(0.26, 3.0), st.floats(0.05, 0.25))
def test_inertial_torque_stays_at_the_reference(pull_nm, ref_nm):
    # pull x acceleration limit is the reference's, unless the floor holds it
    out = gentle_limits(_limits(), pull_nm, ref_nm, 0.0)
    assert np.allclose(pull_nm * out.acceleration_rad_s2, ref_nm * 8.0)


def test_carry_height_clears_the_wall_by_the_part_hanging_below_the_jaws():
    from services.estimation.programs.unknown_objects import carry_height_m, hang_below_jaws_m

    c = np.array([0.06, -0.08, 0.0])  # centre of mass 100 mm across the axis: far end ~200 mm away
    assert np.isclose(hang_below_jaws_m(c), 0.2)
    assert np.isclose(carry_height_m(0.17, c, 0.02, 0.5), 0.17 + 0.02 + 0.2)
    assert np.isclose(carry_height_m(0.17, c, 0.02, 0.15), 0.17 + 0.02 + 0.15)  # capped
    assert np.isclose(carry_height_m(0.10, np.zeros(3), 0.02, 0.2), 0.12)  # centred: the clearance alone
