"""After the jaws open over the drop-off the wrist must no longer carry the part: a part that stays
(wedged between the open jaws, a ring hooked on a finger) is shed by lowering it onto the drop-off
and opening once more; one that still stays ends the run with that reason, not a "placed"."""
from __future__ import annotations

import numpy as np

from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from tests.controller.test_cycle_logic import DT_NS, PARTS, KinematicCell, run_cell


class StickyCell(KinematicCell):
    """The first ``sticky_opens`` openings with a part in the jaws leave it there (the stand-in
    drops a part only when the jaws open over the drop-off)."""

    def __init__(self, arm: ArmModel, parts, sticky_opens: int):
        super().__init__(arm, parts)
        self.sticky_opens = sticky_opens
        self.lowest_tcp_z_m = np.inf

    def apply(self, out) -> None:
        # closing on a part already in the jaws keeps it; opening leaves it the first sticky_opens times
        stays = out.gripper == "close" or (out.gripper == "open" and self.sticky_opens > 0)
        if self.held is not None and stays:
            # the jaws move, the part stays where it is
            if out.gripper == "open":
                self.sticky_opens -= 1
            g = self.arm.cell.gripper.geometry
            self.target_width = g.gap_max_m if out.gripper == "open" else 0.03
            self.width = self.target_width
            self.step += 1
            self.qd = (out.position_rad - self.q) / (DT_NS * 1e-9)
            self.q = out.position_rad.copy()
            return
        if self.held is not None:
            self.lowest_tcp_z_m = min(self.lowest_tcp_z_m, float(self.X_WG(out.position_rad)[2, 3]))
        super().apply(out)


def run(sticky_opens: int):
    ctl, cell, _, events = run_cell(ControllerConfig(), PARTS[:1], make_cell=lambda arm, parts: StickyCell(arm, parts, sticky_opens))
    return ctl, cell, [e for _, e in events]


def details(events, phase: str, edge: str) -> list[str]:
    return [e.detail for e in events if e.phase == phase and e.edge == edge]


def test_a_part_that_left_needs_no_shedding():
    ctl, cell, events = run(sticky_opens=0)
    assert cell.placed == 1 and ctl.finish_reason == "bin empty"
    assert details(events, "shed", "start") == []


def test_a_part_still_carried_after_opening_is_shed_onto_the_dropoff():
    ctl, cell, events = run(sticky_opens=1)
    # the wrist felt the part's 50 g after the jaws opened (above stuck_min_mass_kg)
    assert [int(d.split()[2]) for d in details(events, "shed", "start")] == [50]
    assert details(events, "shed", "end") == [""]
    assert details(events, "attempt", "end") == ["placed"]
    assert cell.placed == 1 and ctl.finish_reason == "bin empty"
    # it was lowered to shed_height_m above the drop-off floor before the second opening
    floor_z_m = ctl.arm.cell.dropoff.floor_centre_W[2]
    assert abs(cell.lowest_tcp_z_m - (floor_z_m + ctl.config.shed_height_m)) < 1e-3


def test_a_part_that_stays_ends_the_run_as_a_failure():
    ctl, cell, events = run(sticky_opens=2)
    assert details(events, "shed", "end") == ["still carrying 50 g"]
    assert details(events, "attempt", "end") == ["failed: stuck in the gripper"]
    assert ctl.finish_reason == "a part is stuck in the gripper"
