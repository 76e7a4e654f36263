"""Gripper geometry for grasp planning and the emulator, loaded from a JSON file.

Gripper frame G: z_G along the approach direction (pointing out of the gripper, towards the part),
x_G along the closing direction of the jaws (for the 2-jaw gripper), origin at the TCP: the centre
between the jaw tips. All lengths in metres.

A jaw is a rectangular finger of cross-section ``jaw_thickness_m`` (radial, along its closing
direction) by ``jaw_width_m`` (tangential). Jaw i closes along the unit direction at angle
``jaw_angles_deg[i]`` about z_G, measured from x_G; its inner face sits at radius ``gap / 2`` from the
TCP axis, where gap runs from ``gap_min_m`` (closed) to ``gap_max_m`` (open). For the parallel-jaw
gripper (angles 0 and 180 deg) gap is the inner distance between the two jaws. The palm is a
rectangle ``palm_x_m`` by ``palm_y_m`` centred on the axis, ``finger_length_m`` above the jaw tips.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config" / "grippers"


@dataclass(frozen=True)
class GripperGeometry:
    """Geometry of a multi-jaw gripper (metres, degrees)."""

    name: str
    jaw_angles_deg: tuple[float, ...]
    jaw_thickness_m: float
    jaw_width_m: float
    finger_length_m: float
    gap_min_m: float
    gap_max_m: float
    palm_x_m: float
    palm_y_m: float
    epsilon_p_m: float

    def __post_init__(self) -> None:
        if len(self.jaw_angles_deg) < 2:
            raise ValueError("a gripper needs at least two jaws")
        for field in ("jaw_thickness_m", "jaw_width_m", "finger_length_m", "palm_x_m", "palm_y_m"):
            if not getattr(self, field) > 0.0:
                raise ValueError(f"{field} must be positive")
        if not 0.0 <= self.gap_min_m < self.gap_max_m:
            raise ValueError("need 0 <= gap_min_m < gap_max_m")
        if self.epsilon_p_m < 0.0:
            raise ValueError("epsilon_p_m must be non-negative")

    @property
    def n_jaws(self) -> int:
        return len(self.jaw_angles_deg)

    @property
    def jaw_directions_G(self) -> np.ndarray:
        """(n_jaws, 2) unit closing directions (x_G, y_G) of the jaws, pointing from the axis outwards."""
        a = np.deg2rad(np.asarray(self.jaw_angles_deg, dtype=float))
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    @property
    def outer_radius_max_m(self) -> float:
        """Radius from the TCP axis of the farthest jaw corner when fully open (m)."""
        r = self.gap_max_m / 2.0 + self.jaw_thickness_m
        return float(np.hypot(r, self.jaw_width_m / 2.0))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["jaw_angles_deg"] = list(self.jaw_angles_deg)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "GripperGeometry":
        d = dict(d)
        d.pop("comment", None)
        d["jaw_angles_deg"] = tuple(float(a) for a in d["jaw_angles_deg"])
        return cls(**d)


def load_gripper(name_or_path: str | Path = "parallel_jaw") -> GripperGeometry:
    """Load a gripper from ``config/grippers/<name>.json`` or from an explicit JSON path."""
    p = Path(name_or_path)
    if p.suffix != ".json":
        p = CONFIG_DIR / f"{name_or_path}.json"
    with open(p, encoding="utf-8") as f:
        return GripperGeometry.from_dict(json.load(f))
