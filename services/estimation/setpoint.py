"""What the controller sends in one cycle."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CycleEventOut:
    phase: str
    edge: str          # "start", "end" or "instant"
    detail: str = ""
    dead_time_s: float = 0.0


@dataclass
class VisionRequestOut:
    grasp_type: str                      # "outer" or "inner"
    min_frame_stamp_ns: int
    exclude_p_W: list[np.ndarray] = field(default_factory=list)
    exclude_radius_m: float = 0.0


@dataclass
class ControlOutput:
    """The answer to one :class:`SensorFrame`: joint setpoints for the next step and side effects."""

    step: int
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray
    gripper: str | None = None           # "open", "close" or None (no change)
    events: list[CycleEventOut] = field(default_factory=list)
    vision_request: VisionRequestOut | None = None
    finished: bool = False               # the run is over (bin empty, attempts used up)
