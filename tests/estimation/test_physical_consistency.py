"""The pseudo-inertia check and the projection onto the physically consistent set."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.dynamics.load_model import inertia_about_com, phi_from_body
from services.estimation.inertial import (
    is_physically_consistent,
    phi_from_pseudo_inertia,
    principal_axes,
    project_to_physical,
    pseudo_inertia,
    second_moments_about_com,
)

from .synthetic import phi_of, random_body


def _triangle_ok(phi) -> bool:
    """The textbook condition, written independently: m > 0, principal moments about the COM
    positive and each at most the sum of the other two."""
    if not phi[0] > 0.0:
        return False
    moments = np.linalg.eigvalsh(inertia_about_com(phi))
    return bool(moments[0] > 0.0 and moments[2] <= moments[0] + moments[1])


def _body_with_moments(moments, seed=0):
    rng = np.random.default_rng(seed)
    from scipy.spatial.transform import Rotation

    R = Rotation.random(random_state=rng).as_matrix()
    return phi_from_body(0.8, np.array([0.01, -0.02, -0.1]), np.diag(moments), R), R


def test_pseudo_inertia_round_trip_and_rigid_bodies_are_consistent():
    rng = np.random.default_rng(1)
    for _ in range(50):
        m, p, I_C, _ = random_body(rng)
        phi = phi_of(m, p, I_C)
        np.testing.assert_allclose(phi_from_pseudo_inertia(pseudo_inertia(phi)), phi, rtol=1e-13, atol=1e-16)
        assert np.linalg.eigvalsh(pseudo_inertia(phi)).min() > 0.0
        assert is_physically_consistent(phi)
        proj = project_to_physical(phi)
        assert not proj.projected
        assert np.array_equal(proj.phi, phi)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.05, 2.0), st.floats(0.05, 2.0), st.floats(0.05, 4.5), st.floats(-1.0, 1.0), st.integers(0, 1000)
)
def test_lmi_check_is_the_triangle_inequality(a, b, c, mass_sign, seed):
    moments = np.array([a, b, c]) * 1e-3
    phi, _ = _body_with_moments(moments, seed)
    if mass_sign < -0.5:
        phi = phi.copy()
        phi[0] = -phi[0]
    lam = second_moments_about_com(phi)
    if abs(np.nan_to_num(lam[0])) < 1e-12:
        return  # on the boundary, either answer is right
    assert is_physically_consistent(phi) == _triangle_ok(phi)


def test_projection_keeps_mass_com_and_principal_axes_and_lands_inside():
    # a plate-like body whose largest moment exceeds the sum of the others (noise on a flat part)
    moments = np.array([2.5e-4, 2.7e-3, 3.05e-3])
    phi, R = _body_with_moments(moments, 3)
    assert not is_physically_consistent(phi) and not _triangle_ok(phi)
    proj = project_to_physical(phi)
    assert proj.projected and proj.min_second_moment_raw < 0.0
    assert is_physically_consistent(proj.phi) and _triangle_ok(proj.phi)
    assert np.array_equal(proj.phi_raw, phi)
    np.testing.assert_allclose(proj.phi[:4], phi[:4], rtol=1e-13)
    before, after = principal_axes(phi), principal_axes(proj.phi)
    # the same axes (each up to its sign)
    np.testing.assert_allclose(np.abs(before.R_SP.T @ after.R_SP), np.eye(3), atol=1e-9)
    # the moment about the thin direction stays, the other two rise by the same amount
    rise = after.moments_kgm2 - before.moments_kgm2
    np.testing.assert_allclose(rise[2], 0.0, atol=1e-15)
    np.testing.assert_allclose(rise[0], rise[1], rtol=1e-9)
    floor = 1e-6 * second_moments_about_com(phi)[2]  # project_to_physical's default floor
    np.testing.assert_allclose(rise[0], floor - proj.min_second_moment_raw, rtol=1e-6)
    # and projecting again changes nothing more than rounding
    again = project_to_physical(proj.phi)
    np.testing.assert_allclose(again.phi, proj.phi, rtol=1e-12, atol=1e-18)


def test_projection_is_the_nearest_consistent_second_moment_with_mass_and_com_held():
    rng = np.random.default_rng(5)
    phi, _ = _body_with_moments(np.array([1e-4, 1.0e-3, 1.3e-3]), 4)
    proj = project_to_physical(phi)
    m, h = phi[0], phi[1:4]

    def sigma_C(p):
        J = pseudo_inertia(p)
        return J[:3, :3] - np.outer(h, h) / m

    d_proj = np.linalg.norm(sigma_C(proj.phi) - sigma_C(phi))
    for _ in range(500):
        # any other consistent body with the same mass and centre of mass is further away
        A = rng.normal(size=(3, 3)) * rng.uniform(1e-3, 5e-2)
        other = pseudo_inertia(phi).copy()
        other[:3, :3] = A @ A.T + np.outer(h, h) / m
        phi_other = phi_from_pseudo_inertia(other)
        assert np.linalg.norm(sigma_C(phi_other) - sigma_C(phi)) >= d_proj - 1e-15


@pytest.mark.parametrize("mass_kg", [0.0, -0.3, 1e-9])
def test_no_positive_mass_still_gives_a_rigid_body(mass_kg):
    phi, _ = _body_with_moments(np.array([1e-3, 2e-3, 2.5e-3]), 7)
    phi = phi.copy()
    phi[0] = mass_kg
    assert not is_physically_consistent(phi)
    proj = project_to_physical(phi)
    assert proj.projected
    assert is_physically_consistent(proj.phi)
    assert np.linalg.eigvalsh(pseudo_inertia(proj.phi)).min() > 0.0
