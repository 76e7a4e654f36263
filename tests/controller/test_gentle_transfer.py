"""A part pulling hard about the jaws is carried with lower joint limits: its inertial torque about
the jaws (pull x acceleration / g) stays what it is at the reference pull."""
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
