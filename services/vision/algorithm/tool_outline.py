"""The tool's outline above the jaws, as prisms along the approach axis (paper Sec. II-C, extended).

The paper checks the palm, "a simple rectangle in the depth map". Above the jaws of this cell's tool
more sticks out than the palm: the ADIS IMU box on one side of the housing (out to y_G = 39 mm where the
housing ends at 25 mm) and the JR3 sensor disc (85 mm across) above the housing. Each solid becomes a
prism along z_G: its cross-section in the x_G-y_G plane (a rectangle or a disc) and the height of its
lowest face above the jaw tips. A depth point collides with a prism when it lies inside the
cross-section and is higher than the prism's bottom.

Heights are taken along -z_G from the jaw tips (the TCP, origin of G); all lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.gripper import GripperGeometry


@dataclass(frozen=True)
class ToolPrism:
    """One solid of the tool seen along the approach axis.

    kind "box": cross-section x_G in [x_min, x_max], y_G in [y_min, y_max]; kind "disc": a disc of
    radius r_m about (x_c, y_c). height_m: its lowest face above the jaw tips (m).
    """

    name: str
    kind: str
    height_m: float
    x_min_m: float = 0.0
    x_max_m: float = 0.0
    y_min_m: float = 0.0
    y_max_m: float = 0.0
    r_m: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("box", "disc"):
            raise ValueError(f"unknown prism kind {self.kind!r}")

    @property
    def reach_m(self) -> float:
        """Farthest point of the cross-section from the TCP axis (m)."""
        if self.kind == "disc":
            return float(np.hypot(self.x_min_m, self.y_min_m) + self.r_m)
        return float(max(np.hypot(x, y) for x in (self.x_min_m, self.x_max_m) for y in (self.y_min_m, self.y_max_m)))

    def contains(self, x_G_m: np.ndarray, y_G_m: np.ndarray, pad_m: float = 0.0) -> np.ndarray:
        """Which points (x_G, y_G) lie inside the cross-section grown by pad_m on every side."""
        pad = np.float32(pad_m)
        if self.kind == "disc":
            dx, dy = x_G_m - np.float32(self.x_min_m), y_G_m - np.float32(self.y_min_m)
            r = np.float32(self.r_m) + pad
            return dx * dx + dy * dy <= r * r
        return ((x_G_m >= np.float32(self.x_min_m) - pad) & (x_G_m <= np.float32(self.x_max_m) + pad)
                & (y_G_m >= np.float32(self.y_min_m) - pad) & (y_G_m <= np.float32(self.y_max_m) + pad))

    def flipped(self) -> "ToolPrism":
        """The prism after a half turn of the tool about z_G."""
        if self.kind == "disc":
            return ToolPrism(self.name, "disc", self.height_m, -self.x_min_m, 0.0, -self.y_min_m, 0.0, self.r_m)
        return ToolPrism(self.name, "box", self.height_m, -self.x_max_m, -self.x_min_m, -self.y_max_m, -self.y_min_m)


def disc(name: str, x_m: float, y_m: float, r_m: float, height_m: float) -> ToolPrism:
    """A disc prism about (x_m, y_m) in G; the centre rides in (x_min_m, y_min_m)."""
    return ToolPrism(name, "disc", height_m, x_min_m=x_m, y_min_m=y_m, r_m=r_m)


@dataclass(frozen=True)
class ToolOutline:
    """The prisms of the tool above the jaws; symmetric() says whether a half turn maps it onto itself."""

    prisms: tuple[ToolPrism, ...]

    @property
    def reach_m(self) -> float:
        return max(p.reach_m for p in self.prisms)

    def flipped(self) -> "ToolOutline":
        return ToolOutline(tuple(p.flipped() for p in self.prisms))

    def symmetric(self) -> bool:
        """True if a half turn about z_G leaves the outline as it is (then both sides test alike)."""
        def key(p: ToolPrism) -> tuple:
            return (p.kind, round(p.height_m, 6), round(p.x_min_m, 6), round(p.x_max_m, 6), round(p.y_min_m, 6), round(p.y_max_m, 6),
                    round(p.r_m, 6))
        return sorted(map(key, self.prisms)) == sorted(map(key, self.flipped().prisms))

    @classmethod
    def palm_only(cls, gripper: GripperGeometry) -> "ToolOutline":
        """The paper's palm rectangle, finger_length above the tips."""
        hx, hy = gripper.palm_x_m / 2.0, gripper.palm_y_m / 2.0
        return cls((ToolPrism("palm", "box", gripper.finger_length_m, -hx, hx, -hy, hy),))

    @classmethod
    def from_wrist(cls, gripper: GripperGeometry, X_SG: np.ndarray, housing_size_m, X_SI: np.ndarray | None = None,
                   imu_size_m=None, jr3_diameter_m: float | None = None) -> "ToolOutline":
        """Outline of housing (a box from the S face down to the palm), IMU box at X_SI and the JR3
        disc (its tool-side face is the S face, z_S = 0), from the cell's wrist description.

        The housing's footprint is at least the palm rectangle, its bottom at least finger_length
        above the tips; boxes turned about other axes than z_S get their bounding rectangle in G."""
        X_GS = np.linalg.inv(np.asarray(X_SG, dtype=float))
        prisms = []

        def box_in_G(name: str, X_S_box: np.ndarray, size: np.ndarray) -> ToolPrism:
            h = 0.5 * np.asarray(size, dtype=float)
            corners = np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            c_S = corners @ X_S_box[:3, :3].T + X_S_box[:3, 3]
            c_G = c_S @ X_GS[:3, :3].T + X_GS[:3, 3]
            # z_G points from the tool towards the part: the lowest face is the largest z_G
            return ToolPrism(name, "box", float(-c_G[:, 2].max()), float(c_G[:, 0].min()), float(c_G[:, 0].max()),
                             float(c_G[:, 1].min()), float(c_G[:, 1].max()))

        hs = np.asarray(housing_size_m, dtype=float)
        X_S_h = np.eye(4)
        X_S_h[2, 3] = 0.5 * hs[2]
        housing = box_in_G("housing", X_S_h, hs)
        hx, hy = gripper.palm_x_m / 2.0, gripper.palm_y_m / 2.0
        prisms.append(ToolPrism("housing", "box", min(housing.height_m, gripper.finger_length_m), min(housing.x_min_m, -hx),
                                max(housing.x_max_m, hx), min(housing.y_min_m, -hy), max(housing.y_max_m, hy)))
        if X_SI is not None and imu_size_m is not None:
            prisms.append(box_in_G("imu", np.asarray(X_SI, dtype=float), np.asarray(imu_size_m, dtype=float)))
        if jr3_diameter_m:
            p_G = X_GS[:3, 3]  # the S origin (centre of the JR3's tool-side face) in G
            prisms.append(disc("jr3", float(p_G[0]), float(p_G[1]), 0.5 * float(jr3_diameter_m), float(-p_G[2])))
        return cls(tuple(prisms))

    @classmethod
    def from_cell(cls, desc) -> "ToolOutline":
        """From a binpick.cell.cell.CellDescription (nominal wrist: housing, ADIS IMU, JR3)."""
        gb = desc.gripper
        return cls.from_wrist(gb.geometry, desc.X_SG, gb.housing_size_m, desc.X_SI, gb.imu_size_m, gb.jr3_diameter_m)
