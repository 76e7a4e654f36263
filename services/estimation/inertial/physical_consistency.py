"""Physical consistency of inertial parameters, and the projection onto the consistent set.

phi = [m, h, I] (h = m c, I about the S origin) belongs to a rigid body iff its pseudo-inertia

    J = [[Sigma, h], [h^T, m]],   Sigma = tr(I)/2 E - I   (the second moment of the mass about S)

is positive semidefinite (Wensing, Kim and Slotine 2017). By the Schur complement this is m > 0 and
Sigma_C = Sigma - h h^T / m >= 0, the second moment about the centre of mass; its eigenvalues are
(I_j + I_k - I_i) / 2 for the principal moments I_i about the centre of mass, so the condition is
the triangle inequality of the principal moments (which implies their positivity).

A least-squares or IV estimate is not constrained to this set: for a flat part (the piston rod,
I3 ~ I1 + I2) noise puts it outside often. :func:`project_to_physical` keeps the mass, the centre of
mass and the principal axes, the best-determined parts of the estimate, and raises the second
moments about the centre of mass that fell below ``min_second_moment_rel`` of the largest to that
floor (the Frobenius-nearest Sigma_C in that set with m and c held). The pose hypotheses of Eq. 6
(centre of mass and principal axes) are therefore the same before and after; the invariant
features' moments change where the estimate was inconsistent. A non-positive mass has no centre of
mass: then J itself is clipped to the floor (the Frobenius-nearest positive definite J).

Pure: arrays in, arrays out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.dynamics.load_model import inertia_matrix, inertia_vector

__all__ = [
    "PhysicalProjection",
    "is_physically_consistent",
    "phi_from_pseudo_inertia",
    "project_to_physical",
    "pseudo_inertia",
    "second_moments_about_com",
]


def pseudo_inertia(phi: np.ndarray) -> np.ndarray:
    """The 4x4 pseudo-inertia J (kg, kg m, kg m^2) of phi (10,)."""
    phi = np.asarray(phi, dtype=float)
    inertia = inertia_matrix(phi)
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = phi[1:4]
    J[3, 3] = phi[0]
    return J


def phi_from_pseudo_inertia(J: np.ndarray) -> np.ndarray:
    """phi (10,) of a pseudo-inertia J (4x4): I = tr(Sigma) E - Sigma."""
    J = 0.5 * (np.asarray(J, dtype=float) + np.asarray(J, dtype=float).T)
    sigma = J[:3, :3]
    phi = np.empty(10)
    phi[0] = J[3, 3]
    phi[1:4] = J[:3, 3]
    phi[4:10] = inertia_vector(np.trace(sigma) * np.eye(3) - sigma)
    return phi


def second_moments_about_com(phi: np.ndarray) -> np.ndarray:
    """Eigenvalues (3,) ascending of Sigma_C (kg m^2), the second moment about the centre of mass;
    NaN for m <= 0."""
    phi = np.asarray(phi, dtype=float)
    if not phi[0] > 0.0:
        return np.full(3, np.nan)
    J = pseudo_inertia(phi)
    h = phi[1:4]
    return np.linalg.eigvalsh(J[:3, :3] - np.outer(h, h) / phi[0])


def is_physically_consistent(phi: np.ndarray) -> bool:
    """m > 0 and Sigma_C >= 0 (J positive semidefinite): the parameters of some rigid body."""
    s = second_moments_about_com(phi)
    return bool(np.all(np.isfinite(s)) and s[0] >= 0.0)


@dataclass(frozen=True)
class PhysicalProjection:
    """A projected estimate.

    Attributes:
        phi: (10,) physically consistent parameters (``phi_raw`` itself when it already was).
        phi_raw: (10,) the estimate as given.
        projected: True when ``phi_raw`` lay outside the set (or within the floor of its boundary).
        min_second_moment_raw: the smallest eigenvalue of the raw Sigma_C (kg m^2; NaN for m <= 0).
    """

    phi: np.ndarray
    phi_raw: np.ndarray
    projected: bool
    min_second_moment_raw: float


def project_to_physical(phi: np.ndarray, min_second_moment_rel: float = 1e-6,
                        min_mass_kg: float = 1e-6) -> PhysicalProjection:
    """The nearest consistent parameters with the mass, centre of mass and principal axes kept.

    Args:
        phi: (10,) inertial parameters in S.
        min_second_moment_rel: floor of Sigma_C's eigenvalues, a share of its largest (> 0 keeps the
            result strictly inside the set, so rounding cannot take it out again).
        min_mass_kg: below this mass (or with no positive second moment about the centre of mass)
            J's eigenvalues are clipped to ``min_second_moment_rel`` of its largest instead.
    """
    phi_raw = np.asarray(phi, dtype=float).copy()
    m = float(phi_raw[0])
    J = pseudo_inertia(phi_raw)
    if m > min_mass_kg:
        h = phi_raw[1:4]
        sigma_C = J[:3, :3] - np.outer(h, h) / m
        lam, U = np.linalg.eigh(0.5 * (sigma_C + sigma_C.T))
        if lam[-1] > 0.0:
            floor = min_second_moment_rel * float(lam[-1])
            if lam[0] >= floor:
                return PhysicalProjection(phi_raw, phi_raw, False, float(lam[0]))
            J_new = J.copy()
            J_new[:3, :3] = (U * np.maximum(lam, floor)) @ U.T + np.outer(h, h) / m
            return PhysicalProjection(phi_from_pseudo_inertia(J_new), phi_raw, True, float(lam[0]))
        lam_min = float(lam[0])
    else:
        lam_min = float("nan")
    # no centre of mass, or no second moment about it: the nearest positive definite J
    lam, U = np.linalg.eigh(J)
    floor = min_second_moment_rel * max(float(lam[-1]), min_mass_kg)
    return PhysicalProjection(phi_from_pseudo_inertia((U * np.maximum(lam, floor)) @ U.T), phi_raw, True, lam_min)
