"""Arm parameters: primitive inertias against numerical integration, link data, validation."""

import math
from dataclasses import replace

import numpy as np
import pytest

from binpick.dynamics.load_model import com, inertia_about_com
from binpick.robot import RX60, Primitive
from binpick.robot.parameters import RX60_DATASHEET_VELOCITY_DEG_S


def axisymmetric_moments(kind, h, r, n=1500):
    """Volume, I_axis/rho and I_perp/rho (about the centre) by midpoint integration over (rho, z)."""
    half = h / 2 + (r if kind == "capsule" else 0.0)
    rr = (np.arange(n) + 0.5) / n * r
    zz = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * half - half
    R, Z = np.meshgrid(rr, zz)
    inside = np.ones_like(R, dtype=bool)
    if kind == "capsule":
        cap = np.abs(Z) > h / 2
        inside = ~cap | ((np.abs(Z) - h / 2) ** 2 + R**2 <= r * r)
    dV = 2 * math.pi * R * (r / n) * (2 * half / (2 * n)) * inside
    vol = dV.sum()
    i_axis = (R**2 * dV).sum()
    i_perp = ((R**2 / 2 + Z**2) * dV).sum()
    return vol, i_axis, i_perp


@pytest.mark.parametrize("kind", ["cylinder", "capsule"])
def test_primitive_inertia_matches_numerical_integration(kind):
    h, r, m = 0.29, 0.065, 8.0
    vol, i_axis, i_perp = axisymmetric_moments(kind, h, r)
    rho = m / vol
    # Along x, offset from the link origin: check the moments about the centre of mass.
    prim = Primitive(kind, (0.1, 0.02, 0.3), (0.1 + h, 0.02, 0.3), r, m)
    phi = prim.phi()
    np.testing.assert_allclose(phi[0], m, rtol=1e-15)
    np.testing.assert_allclose(com(phi), [0.1 + h / 2, 0.02, 0.3], atol=1e-15)
    np.testing.assert_allclose(
        inertia_about_com(phi), np.diag([rho * i_axis, rho * i_perp, rho * i_perp]), rtol=2e-4, atol=1e-9
    )


def test_rx60_geometry_and_limits():
    p = RX60
    assert (p.c1_m, p.c2_m, p.c3_m, p.c4_m) == (0.341, 0.290, 0.310, 0.065)
    assert p.reach_m == pytest.approx(0.600)
    np.testing.assert_allclose(
        np.degrees(p.velocity_limit_rad_s), 0.5 * np.array(RX60_DATASHEET_VELOCITY_DEG_S)
    )
    assert all(lo < h < hi for lo, h, hi in zip(p.joint_lower_rad, p.q_home_rad, p.joint_upper_rad))
    assert np.degrees(p.upper[0]) == pytest.approx(160.0)


def test_rx60_links_are_physical():
    assert len(RX60.links) == 7
    assert sum(link.mass_kg for link in RX60.links) == pytest.approx(41.5)
    for link in RX60.links:
        I_C = link.inertia_about_com_kgm2
        moments = np.linalg.eigvalsh(I_C)
        assert moments.min() > 0.0, link.name
        # Triangle inequality of principal moments (a real mass distribution).
        assert moments[2] <= moments[0] + moments[1] + 1e-12, link.name
    # The wrist link's centre of mass lies between the wrist centre and the flange (on its z axis).
    p_LC = RX60.links[5].p_LC_m
    assert abs(p_LC[0]) < 1e-15 and abs(p_LC[1]) < 1e-15 and 0.0 < p_LC[2] < RX60.c4_m


def test_parameters_are_immutable_and_validated():
    with pytest.raises(AttributeError):
        RX60.c2_m = 0.3  # type: ignore[misc]
    with pytest.raises(ValueError):
        RX60.joint_positions_at_zero_m[0, 0] = 1.0
    with pytest.raises(ValueError, match="lower limit"):
        replace(RX60, joint_lower_rad=RX60.joint_upper_rad)
    with pytest.raises(ValueError, match="6 entries"):
        replace(RX60, velocity_limit_rad_s=(1.0,) * 5)
    with pytest.raises(ValueError, match="positive"):
        replace(RX60, jerk_limit_rad_s3=(0.0,) * 6)
    with pytest.raises(ValueError, match="kind"):
        Primitive("box", (0, 0, 0), (0, 0, 1), 0.1, 1.0)
