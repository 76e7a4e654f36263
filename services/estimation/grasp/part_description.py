"""What the grasp-pose estimation needs to know about a known part (its CAD data).

The parts catalogue (``binpick.cell.parts.PartCAD``, from ``config/parts/*.json``) converts with
:meth:`PartDescription.from_cad`; this module states the fields used here, including two the
catalogue does not carry: volume sample points and the part's symmetries. Part frame O: the CAD
frame of the part, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property

import numpy as np

from binpick.cell.parts import PartCAD
from binpick.dynamics.load_model import phi_from_body
from binpick.geometry.transforms import make_X

from ..inertial.principal_axes import PrincipalAxes, principal_axes
from ..inertial.reference_features import ReferenceFeatures
from .errors import InvalidPartDescriptionError

__all__ = ["GraspType", "Bore", "PartDescription"]


class GraspType(Enum):
    """How the gripper holds the part: jaws closing on its outside, or opening inside a bore."""

    INNER = "inner"
    OUTER = "outer"


@dataclass(frozen=True)
class Bore:
    """A cylindrical through-hole of the part.

    Attributes:
        p_O: (3,) centre of the bore at mid-depth, in O (m).
        axis_O: (3,) unit axis of the bore in O.
        diameter_m: bore diameter (m).
        length_m: bore depth = the part's thickness around it (m).
    """

    p_O: np.ndarray
    axis_O: np.ndarray
    diameter_m: float
    length_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_O", np.asarray(self.p_O, dtype=float).reshape(3))
        a = np.asarray(self.axis_O, dtype=float).reshape(3)
        if abs(np.linalg.norm(a) - 1.0) > 1e-9:
            raise InvalidPartDescriptionError("bore axis must be a unit vector")
        object.__setattr__(self, "axis_O", a)
        if not (self.diameter_m > 0.0 and self.length_m > 0.0):
            raise InvalidPartDescriptionError("bore diameter and length must be positive")


@dataclass(frozen=True)
class PartDescription:
    """CAD data of a known part, as used for pose hypotheses, pruning and the stop rule.

    Attributes:
        name: part name.
        mass_kg: nominal mass.
        p_OC: (3,) centre of mass in O (m).
        inertia_C_O: (3, 3) inertia about the centre of mass, in O axes (kg m^2).
        thickness_m: thickness of the (flat) part along its thinnest direction (m).
        bores: the bores an inner grasp can use.
        sample_points_O: (N, 3) points spread uniformly over the part's volume, in O (m): the CAD
            geometry for the jaw/palm checks and for predicting the part's look in the depth image.
        symmetry_rotations_O: rotations (3, 3) about the COM, in O axes, that map the part onto
            itself (besides E), e.g. Rot(x, pi) for a rod symmetric about its long axis x. Hypotheses
            that differ by one are the same physical pose and are merged.
        mass_std_kg: part-to-part standard deviation of the mass (tolerance), for Sigma_fQ.
        principal_moments_std_kgm2: (3,) standard deviations of the principal moments, ordered as
            ``principal_moments_kgm2`` (ascending).

    Derived: ``principal_moments_kgm2`` (ascending), ``R_OP`` (proper rotation, columns the
    principal axes in O), ``X_OP`` (principal frame in O), ``phi_O``, ``reference_features``.
    """

    name: str
    mass_kg: float
    p_OC: np.ndarray
    inertia_C_O: np.ndarray
    thickness_m: float
    bores: tuple[Bore, ...] = ()
    sample_points_O: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    symmetry_rotations_O: tuple[np.ndarray, ...] = ()
    mass_std_kg: float = 0.0
    principal_moments_std_kgm2: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if not self.mass_kg > 0.0:
            raise InvalidPartDescriptionError("mass must be positive")
        object.__setattr__(self, "p_OC", np.asarray(self.p_OC, dtype=float).reshape(3))
        I = np.asarray(self.inertia_C_O, dtype=float).reshape(3, 3)
        if not np.allclose(I, I.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(I).max())):
            raise InvalidPartDescriptionError("inertia must be symmetric")
        object.__setattr__(self, "inertia_C_O", I)
        pts = np.asarray(self.sample_points_O, dtype=float).reshape(-1, 3)
        object.__setattr__(self, "sample_points_O", pts)
        object.__setattr__(
            self,
            "symmetry_rotations_O",
            tuple(np.asarray(R, dtype=float).reshape(3, 3) for R in self.symmetry_rotations_O),
        )
        object.__setattr__(
            self,
            "principal_moments_std_kgm2",
            np.asarray(self.principal_moments_std_kgm2, dtype=float).reshape(3),
        )

    @classmethod
    def from_cad(
        cls,
        cad: PartCAD,
        sample_points_O: np.ndarray | None = None,
        symmetry_rotations_O: tuple[np.ndarray, ...] = (),
    ) -> "PartDescription":
        """From the parts catalogue's :class:`binpick.cell.parts.PartCAD`.

        The catalogue has no volume samples and no symmetries (yet): pass them if known. Without
        sample points the inner-grasp (bore) checks work, the outer-grasp check prunes everything,
        the palm check passes and no visual prediction is possible.
        """
        bores = tuple(Bore(b.centre_O, b.axis_O, b.diameter_m, b.depth_m) for b in cad.bores)
        t = cad.tolerances
        moments = np.sort(np.linalg.eigvalsh(np.asarray(cad.I_C_O, dtype=float)))
        return cls(
            name=cad.name,
            mass_kg=cad.mass_kg,
            p_OC=cad.p_OC,
            inertia_C_O=cad.I_C_O,
            thickness_m=cad.thickness_m,
            bores=bores,
            sample_points_O=np.zeros((0, 3)) if sample_points_O is None else sample_points_O,
            symmetry_rotations_O=symmetry_rotations_O,
            mass_std_kg=t.mass_rel_std * cad.mass_kg,
            principal_moments_std_kgm2=t.principal_moments_rel_std * moments,
        )

    @cached_property
    def phi_O(self) -> np.ndarray:
        """(10,) inertial parameters in O, about O's origin."""
        return phi_from_body(self.mass_kg, self.p_OC, self.inertia_C_O)

    @cached_property
    def principal(self) -> PrincipalAxes:
        """Principal axes of the CAD part in O (same convention as the estimate's)."""
        return principal_axes(self.phi_O)

    @property
    def principal_moments_kgm2(self) -> np.ndarray:
        """(3,) principal moments I1 <= I2 <= I3 about the COM (kg m^2)."""
        return self.principal.moments_kgm2

    @property
    def R_OP(self) -> np.ndarray:
        """(3, 3) principal axes in O (columns, proper rotation), ordered as the moments."""
        return self.principal.R_SP

    @property
    def X_OP(self) -> np.ndarray:
        """4x4 pose of the principal frame P (origin at the COM) in O."""
        return make_X(self.R_OP, self.p_OC)

    @property
    def reference_features(self) -> ReferenceFeatures:
        """f_Q and Sigma_fQ from the nominal values and the tolerances (needs positive stds)."""
        return ReferenceFeatures.from_tolerances(
            self.mass_kg,
            self.principal_moments_kgm2,
            self.mass_std_kg,
            self.principal_moments_std_kgm2,
        )
