"""Centre of mass and principal axes of inertia from phi (paper Eq. 5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.dynamics.load_model import com, inertia_about_com

from .errors import NonPhysicalParametersError

__all__ = ["PrincipalAxes", "principal_axes"]


@dataclass(frozen=True)
class PrincipalAxes:
    """Principal frame P of a body whose parameters are given in a frame S.

    Attributes:
        mass_kg: mass (kg).
        p_SC: (3,) centre of mass in S (m); the origin of P.
        I_C_S: (3, 3) inertia about the centre of mass, in S axes (kg m^2).
        moments_kgm2: (3,) principal moments I1 <= I2 <= I3 (kg m^2).
        R_SP: (3, 3) proper rotation (det +1) whose columns are the principal axes belonging to
            ``moments_kgm2``, in S. Each axis' sign is arbitrary (the four-fold ambiguity of Eq. 6).
    """

    mass_kg: float
    p_SC: np.ndarray
    I_C_S: np.ndarray
    moments_kgm2: np.ndarray
    R_SP: np.ndarray

    @property
    def X_SP(self) -> np.ndarray:
        """4x4 pose of the principal frame in S: Trans(p_SC) R_SP (Eq. 6 with M = E)."""
        X = np.eye(4)
        X[:3, :3] = self.R_SP
        X[:3, 3] = self.p_SC
        return X


def principal_axes(phi: np.ndarray) -> PrincipalAxes:
    """Parallel-axis theorem to the COM, eigendecomposition, a proper rotation.

    Args:
        phi: (10,) inertial parameters in S (paper Eq. 2; inertia about the S origin).

    Raises:
        NonPhysicalParametersError: for m <= 0.
    """
    phi = np.asarray(phi, dtype=float)
    if not phi[0] > 0.0:
        raise NonPhysicalParametersError(f"mass {phi[0]!r} kg: no centre of mass")
    p_SC = com(phi)
    I_C = inertia_about_com(phi)
    I_C = 0.5 * (I_C + I_C.T)
    moments, R = np.linalg.eigh(I_C)  # ascending eigenvalues, orthonormal eigenvectors
    if np.linalg.det(R) < 0.0:
        R[:, 2] = -R[:, 2]
    return PrincipalAxes(float(phi[0]), p_SC, I_C, moments, R)
