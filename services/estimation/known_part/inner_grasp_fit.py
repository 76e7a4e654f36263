"""The inner grasp's two free DoFs fitted to the whole estimate (an addition to Eq. 6).

In an inner grasp the bore's axis lies along z_G and the jaws centre the bore along x_G (Sec. IV-B:
"the inside grasp eliminates all but two DoFs"); what is left is the angle about the approach axis,
the bore's offset along y_G (the jaws' width lets it sit off-centre) and its depth along z_G. Eq. 6
takes the angle from the principal axes of the inertia about the centre of mass alone; here the
constrained model phi(yaw, p_GO, s) = s * phi_CAD moved to X_SG X_GO(yaw, p) is fitted to the whole
estimate (centre of mass and inertia about S together), weighted by its covariance, with priors on
the offsets (x_G: the jaws centre it; y_G, z_G: vision and the grasp depth) and on the instance's
mass scale s. Started from the chosen Eq. 6 hypothesis, it keeps that hypothesis' flip.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from binpick.dynamics.load_model import transform_phi
from binpick.geometry.transforms import make_X, rot_z
from services.estimation.grasp import PartDescription


def fit_inner_grasp(phi_obj_S: np.ndarray, cov_obj: np.ndarray, part: PartDescription, X_SG: np.ndarray,
                    X_GO_init: np.ndarray, prior_std_m: tuple[float, float, float] = (0.001, 0.005, 0.003),
                    mass_scale_std: float = 0.01) -> np.ndarray:
    """X_GO (4x4) refined from ``X_GO_init`` (an inner-grasp hypothesis) by the constrained fit.

    Args:
        phi_obj_S: (10,) estimated object parameters in S; cov_obj (10, 10) their covariance.
        part: CAD description (phi_O about O).
        X_SG: pose of G in S.
        X_GO_init: the starting hypothesis; its bore axis sign (z_O along +-z_G) is kept.
        prior_std_m: one-sigma priors of the O origin's offset from X_GO_init along x_G, y_G, z_G (m).
        mass_scale_std: one-sigma prior of the instance's density scale about 1.
    """
    flip = np.eye(3) if X_GO_init[2, 2] >= 0.0 else np.diag([1.0, -1.0, -1.0])
    R0 = X_GO_init[:3, :3] @ flip.T
    yaw0 = float(np.arctan2(R0[1, 0], R0[0, 0]))
    p0 = X_GO_init[:3, 3].copy()
    evals, evecs = np.linalg.eigh(0.5 * (cov_obj + cov_obj.T))
    evals = np.maximum(evals, 1e-12 * evals.max())
    W_half = (evecs / np.sqrt(evals)).T  # W_half^T W_half = cov^-1
    prior = np.asarray(prior_std_m, float)

    def X_of(theta):
        return make_X(rot_z(theta[0]) @ flip, theta[1:4])

    def residuals(theta):
        model = theta[4] * transform_phi(part.phi_O, X_SG @ X_of(theta))
        return np.concatenate([W_half @ (phi_obj_S - model), (theta[1:4] - p0) / prior, [(theta[4] - 1.0) / mass_scale_std]])

    sol = least_squares(residuals, np.r_[yaw0, p0, 1.0], method="lm", x_scale=np.r_[0.1, prior, mass_scale_std])
    return X_of(sol.x)
