"""An approach that stops on contact: with the jaws already deep enough around the part, the
controller backs off the contact and grasps there; shallower, or with the option off, the attempt
fails as a collision and the arm retracts. A pose whose jaws go down to the floor beside a thin
part (``to_support``) expects the contact: it aims past the floor and grasps just above it."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.sensor_frame import SensorFrame
from tests.controller.test_cycle_logic import KinematicCell, run_cell

TOP_Z_M = 0.09
PART = (0.36, 0.02, TOP_Z_M, 0.05)
CONTACT_FORCE_N = 40.0


class TouchingCell(KinematicCell):
    """A jaw lands on something ``touch_depth_m`` below the part's top (a flank of the part or a
    neighbour): the wrist feels CONTACT_FORCE_N while the TCP is below that level."""

    def __init__(self, arm: ArmModel, parts, touch_depth_m: float):
        super().__init__(arm, parts)
        self.touch_depth_m = touch_depth_m
        self.close_z_m: list[float] = []

    def frame(self) -> SensorFrame:
        f = super().frame()
        tcp = self.X_WG(self.q)[:3, 3]
        for p in self.parts:
            if p is not self.held and np.hypot(*(p["p_W"][:2] - tcp[:2])) < 0.01 and tcp[2] < p["p_W"][2] - self.touch_depth_m:
                f.force_S_n = f.force_S_n + np.array([0.0, 0.0, CONTACT_FORCE_N])
        return f

    def apply(self, out) -> None:
        if out.gripper == "close":
            self.close_z_m.append(float(self.X_WG(out.position_rad)[2, 3]))
        super().apply(out)


def run(config: ControllerConfig, touch_depth_m: float):
    ctl, cell, _, events = run_cell(config, [PART], make_cell=lambda arm, parts: TouchingCell(arm, parts, touch_depth_m))
    return ctl, cell, [e for _, e in events]


def details(events, phase: str, edge: str) -> list[str]:
    return [e.detail for e in events if e.phase == phase and e.edge == edge]


CONFIG = ControllerConfig(contact_grasp_min_depth_m=0.010, contact_backoff_m=0.002, max_consecutive_failures=2)


def test_a_contact_deep_around_the_part_is_grasped_there():
    # the stand-in vision says d_a = 30 mm: the planned grasp is 26 mm down, the jaw touches at 15 mm
    ctl, cell, events = run(CONFIG, touch_depth_m=0.015)
    approach = details(events, "approach", "end")
    assert approach[0].startswith("contact: grasping")
    assert details(events, "attempt", "end")[0] == "placed"
    assert cell.placed == 1 and ctl.finish_reason == "bin empty"
    # closed the back-off above where the contact was felt (within a cycle's travel), not where the
    # braking ended further down, and well above the planned 26 mm
    depth_m = TOP_Z_M - cell.close_z_m[0]
    assert abs(depth_m - (0.015 - 0.002)) < 0.001
    assert int(approach[0].split()[2]) == round(1000 * depth_m)


def test_a_shallow_contact_is_a_collision():
    _, cell, events = run(CONFIG, touch_depth_m=0.005)
    assert details(events, "approach", "end")[0] == "contact 5 mm below the top: too shallow to grasp"
    assert details(events, "attempt", "end")[0] == "failed: collision"
    assert cell.close_z_m == [] and cell.placed == 0


def test_with_the_option_off_every_contact_is_a_collision():
    _, cell, events = run(replace(CONFIG, contact_grasp_min_depth_m=0.0), touch_depth_m=0.015)
    assert details(events, "attempt", "end")[0] == "failed: collision"
    assert cell.close_z_m == []


class FloorCell(TouchingCell):
    """Vision's poses send the jaws down to the floor beside a thin part, d_a = its 6 mm thickness."""

    def vision(self, request_stamp_ns: int):
        reply = super().vision(request_stamp_ns)
        return replace(reply, approach_depth_m=0.006, to_support=True) if reply.status == "pose" else reply


def test_jaws_sent_down_to_the_floor_grasp_just_above_it():
    ctl, cell, _, evs = run_cell(CONFIG, [PART], make_cell=lambda arm, parts: FloorCell(arm, parts, 0.006))
    events = [e for _, e in evs]
    assert details(events, "attempt", "start")[0].endswith("jaws down to the floor")
    assert details(events, "approach", "end")[0].startswith("contact: grasping")
    assert cell.placed == 1
    # closed support_backoff_m above the floor (6 mm below the top), though the part is thinner than
    # contact_grasp_min_depth_m: the contact was where the pose said the floor is
    depth_m = TOP_Z_M - cell.close_z_m[0]
    assert abs(depth_m - (0.006 - CONFIG.support_backoff_m)) < 0.001


def test_a_floor_grasp_that_lands_too_high_is_a_collision():
    _, cell, _, evs = run_cell(CONFIG, [PART], make_cell=lambda arm, parts: FloorCell(arm, parts, 0.002))
    events = [e for _, e in evs]
    assert details(events, "attempt", "end")[0] == "failed: collision"
    assert cell.close_z_m == []
