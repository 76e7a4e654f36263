"""Vision's hypotheses as foxglove.SceneUpdate entities: the jaws' footprint at each evaluated
gripper pose (the chosen one green, other valid ones yellow), a red mark where a rejected hypothesis
was, and why it was rejected in the entity's metadata. Each update first deletes the previous
request's entities."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from binpick.cell.gripper import GripperGeometry
from binpick.geometry.transforms import make_X
from binpick.viz.frames import WORLD
from binpick.viz.messages import set_color, set_fox_pose, set_timestamp
from binpick.viz.scene import add_cube, add_sphere, jaw_centres_G

CHOSEN_GREEN = (0.1, 0.85, 0.2, 0.8)
VALID_YELLOW = (0.95, 0.85, 0.1, 0.6)
REJECTED_RED = (0.9, 0.15, 0.1, 0.8)


@dataclass(frozen=True)
class HypothesisView:
    """One evaluated hypothesis as drawn: its gripper pose if it has one, else the point it was
    found at (W, m), and what vision said about it (reason "" = valid)."""

    index: int
    X_WG: np.ndarray | None
    p_W: np.ndarray
    reason: str
    score_m: float
    approach_depth_m: float
    pixel: tuple[float, float]
    chosen: bool = False


def footprints(hypotheses: list[HypothesisView], gripper: GripperGeometry, stamp_ns: int, status: str = "") -> SceneUpdate:
    update = SceneUpdate()
    deletion = update.deletions.add(type=SceneEntityDeletion.ALL)
    set_timestamp(deletion.timestamp, stamp_ns)
    jaw_size = (gripper.jaw_thickness_m, gripper.jaw_width_m, gripper.finger_length_m)
    for h in hypotheses:
        verdict = "chosen" if h.chosen else ("valid" if not h.reason else "rejected")
        e = update.entities.add(id=f"hypothesis/{h.index}", frame_id=WORLD, frame_locked=False)
        set_timestamp(e.timestamp, stamp_ns)
        for k, v in (("verdict", verdict), ("reason", h.reason or "valid"), ("score_m", f"{h.score_m:.4f}"),
                     ("approach_depth_m", f"{h.approach_depth_m:.4f}"), ("pixel", f"{h.pixel[0]:.1f},{h.pixel[1]:.1f}"),
                     ("status", status)):
            e.metadata.add(key=k, value=v)
        if h.X_WG is not None:
            rgba = CHOSEN_GREEN if h.chosen else (VALID_YELLOW if not h.reason else REJECTED_RED)
            for p_G in jaw_centres_G(gripper.gap_max_m, gripper.jaw_thickness_m, gripper.finger_length_m):
                add_cube(e, h.X_WG @ make_X(np.eye(3), p_G), jaw_size, rgba)
            arrow = e.arrows.add(shaft_length=0.05, shaft_diameter=0.004, head_length=0.015, head_diameter=0.01)
            # the arrow points along z_G (the approach) and ends at the TCP
            X_arrow = h.X_WG @ make_X(np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float), [0.0, 0.0, -0.065])
            set_fox_pose(arrow.pose, X_arrow)
            set_color(arrow.color, rgba)
        else:
            add_sphere(e, h.p_W, 0.006, REJECTED_RED)
        if h.reason:
            text = e.texts.add(billboard=True, font_size=12.0, scale_invariant=True, text=h.reason)
            set_fox_pose(text.pose, make_X(np.eye(3), h.p_W + [0.0, 0.0, 0.02]))
            set_color(text.color, REJECTED_RED)
    return update
