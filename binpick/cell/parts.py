"""Parts catalogue: the "CAD data" of known parts, read from ``config/parts/<name>.json``.

Object frame O of a part is defined in its JSON file (for the piston rod: origin at the big-end bore
centre at mid-thickness, x_O towards the small end, z_O along the bore axes). Everything in metres,
kilograms and kg m^2. Services may read this file; it is what a CAD system would give them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.dynamics.load_model import phi_from_body

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config" / "parts"


@dataclass(frozen=True)
class Bore:
    """A cylindrical hole of a part: centre and axis in O, diameter and depth in m."""

    name: str
    centre_O: np.ndarray
    axis_O: np.ndarray
    diameter_m: float
    depth_m: float


@dataclass(frozen=True)
class PartTolerances:
    """One-sigma manufacturing spread of the inertial data (relative or in m)."""

    mass_rel_std: float
    com_std_m: float
    principal_moments_rel_std: float


@dataclass(frozen=True)
class PartCAD:
    """CAD data of a known part.

    Attributes:
        mass_kg: mass.
        p_OC: (3,) centre of mass in O (m).
        I_C_O: 3x3 inertia about the centre of mass, in O's axes (kg m^2).
        principal_moments: (3,) ascending eigenvalues of I_C_O (kg m^2).
        R_OP: 3x3 rotation whose columns are the principal axes (right-handed), in O.
        bores: holes usable for inner grasps.
        thickness_m: extent of the part along z_O.
        extent_O_m: (3,) bounding-box size along the axes of O.
        geometry: the dimensions the part is built from (free-form, read by the emulator).
    """

    name: str
    mass_kg: float
    p_OC: np.ndarray
    I_C_O: np.ndarray
    principal_moments: np.ndarray
    R_OP: np.ndarray
    bores: tuple[Bore, ...]
    thickness_m: float
    extent_O_m: np.ndarray
    tolerances: PartTolerances
    density_kg_m3: float
    geometry: dict

    def phi_O(self) -> np.ndarray:
        """Inertial parameter vector (paper Eq. 2) in O, inertia about O's origin."""
        return phi_from_body(self.mass_kg, self.p_OC, self.I_C_O)

    def feature_vector(self) -> np.ndarray:
        """Invariant features f = [m, I1, I2, I3] of the paper's Section III-C."""
        return np.concatenate([[self.mass_kg], self.principal_moments])

    def feature_covariance(self) -> np.ndarray:
        """Diagonal covariance of the feature vector from the tolerances (kg^2, (kg m^2)^2)."""
        t = self.tolerances
        sig = np.concatenate(
            [[t.mass_rel_std * self.mass_kg], t.principal_moments_rel_std * self.principal_moments]
        )
        return np.diag(sig**2)

    @classmethod
    def from_dict(cls, d: dict) -> "PartCAD":
        bores = tuple(
            Bore(
                name=b["name"],
                centre_O=np.asarray(b["centre_O_m"], dtype=float),
                axis_O=np.asarray(b["axis_O"], dtype=float),
                diameter_m=float(b["diameter_m"]),
                depth_m=float(b["depth_m"]),
            )
            for b in d.get("bores", [])
        )
        tol = d["tolerances"]
        return cls(
            name=d["name"],
            mass_kg=float(d["mass_kg"]),
            p_OC=np.asarray(d["com_O_m"], dtype=float),
            I_C_O=np.asarray(d["inertia_com_O_kgm2"], dtype=float),
            principal_moments=np.asarray(d["principal_moments_kgm2"], dtype=float),
            R_OP=np.asarray(d["principal_axes_O"], dtype=float),
            bores=bores,
            thickness_m=float(d["thickness_m"]),
            extent_O_m=np.asarray(d["extent_O_m"], dtype=float),
            tolerances=PartTolerances(
                mass_rel_std=float(tol["mass_rel_std"]),
                com_std_m=float(tol["com_std_m"]),
                principal_moments_rel_std=float(tol["principal_moments_rel_std"]),
            ),
            density_kg_m3=float(d["density_kg_m3"]),
            geometry=d["geometry"],
        )


def load_part(name_or_path: str | Path = "piston_rod") -> PartCAD:
    """Load a part from ``config/parts/<name>.json`` or from an explicit JSON path."""
    p = Path(name_or_path)
    if p.suffix != ".json":
        p = CONFIG_DIR / f"{name_or_path}.json"
    with open(p, encoding="utf-8") as f:
        return PartCAD.from_dict(json.load(f))
