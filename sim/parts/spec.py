"""A part instance as the scene builder needs it: primitives and/or meshes, density, initial pose."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.parts.primitives import Primitive


@dataclass(frozen=True)
class MeshGeom:
    """A mesh geom of a part: asset file name (bytes in ``PartSpec.assets``), scale, role.

    role "collision": MuJoCo takes the convex hull for contacts and gives it mass from the density;
    role "visual": rendered only (no contacts, no mass); role "both".
    """

    asset: str
    scale: float = 1.0
    role: str = "both"


@dataclass(frozen=True)
class PartSpec:
    """One part in a scene.

    Attributes:
        name: unique body name (also the truth name).
        kind: catalogue kind: "piston_rod", "metal_blank", "toy_plastic", "toy_wood", "ycb", "blob",
            "user".
        density_kg_m3: density of every geom with mass.
        prims: primitive geoms in the part frame O.
        meshes: mesh geoms in O.
        assets: {file name: bytes} for the meshes.
        X_WO: initial pose (4x4) in W.
        rgba: colour of mesh geoms.
        prims_visible: render the primitives (else they are in the hidden collision group 3).
    """

    name: str
    kind: str
    density_kg_m3: float
    prims: tuple[Primitive, ...] = ()
    meshes: tuple[MeshGeom, ...] = ()
    assets: dict = field(default_factory=dict, compare=False)
    X_WO: np.ndarray = field(default_factory=lambda: np.eye(4), compare=False)
    rgba: tuple[float, float, float, float] = (0.7, 0.6, 0.5, 1.0)
    prims_visible: bool = True  # False: the primitives only collide; a visual mesh is rendered

    def with_pose(self, X_WO: np.ndarray) -> "PartSpec":
        return PartSpec(self.name, self.kind, self.density_kg_m3, self.prims, self.meshes, self.assets,
                        np.asarray(X_WO, dtype=float).copy(), self.rgba, self.prims_visible)
