"""When no pose passes, the cell pushes the pile and looks again: the plan (a function of vision's
candidate points) and the program against a kinematic stand-in whose parts move when the closed
jaws sweep into them."""
from __future__ import annotations

import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.config import ControllerConfig
from services.estimation.motion import JointLimits, limit_violations
from services.estimation.programs.rearrange import distance_to_wall_m, plan_push, push_orientation
from services.estimation.vision_link import VisionHypothesis, VisionPose
from tests.controller.test_cycle_logic import KinematicCell, run_cell

CELL = load_cell()
BIN = CELL.bin
C = BIN.floor_centre_W
REACH_M = 0.03


def test_a_push_drags_the_higher_of_two_touching_parts_away_from_the_other():
    a, b = C + [0.0, 0.0, 0.05], C + [0.04, 0.0, 0.04]
    plan = plan_push(np.array([a, b]), np.array([0.02, 0.01]), BIN, REACH_M)
    assert np.allclose(plan.target_W, a)
    assert plan.direction_W[0] < -0.99  # away from the other part
    assert np.allclose(plan.start_W[:2], a[:2])  # the jaws come down on the target
    assert plan.start_W[2] == a[2] - 0.02 and plan.length_m > 0.05
    behind = plan_push(np.array([a, b]), np.array([0.02, 0.01]), BIN, REACH_M, lead_m=0.03)
    assert np.isclose(behind.start_W[0], a[0] + 0.03)  # or behind it, on the side it is pushed from


def test_a_second_push_goes_for_another_part():
    a, b = C + [0.0, 0.0, 0.05], C + [0.06, 0.0, 0.04]
    plan = plan_push(np.array([a, b]), np.array([0.02, 0.01]), BIN, REACH_M, avoid_W=[a + [0.01, 0.0, 0.0]])
    assert np.allclose(plan.target_W, b)
    # with every candidate pushed already, the most prominent again
    again = plan_push(np.array([a, b]), np.array([0.02, 0.01]), BIN, REACH_M, avoid_W=[a, b])
    assert np.allclose(again.target_W, a)


def test_a_part_by_a_wall_is_pushed_towards_the_centre_and_the_sweep_stays_inside():
    half = 0.5 * BIN.inner_size_m
    by_wall = C + [half[0] - 0.01, 0.0, 0.03]
    other = C + [half[0] - 0.01, -0.05, 0.02]  # alone it would push along the wall
    plan = plan_push(np.array([by_wall, other]), np.array([0.02, 0.01]), BIN, REACH_M)
    assert plan.direction_W[0] < -0.9
    for p in (plan.start_W, plan.end_W):
        assert distance_to_wall_m(BIN, p) >= REACH_M + 0.005 - 1e-9
    # never lower than the floor clearance, however deep the part lies
    flat = plan_push(np.array([C + [0.0, 0.0, 0.004]]), np.array([0.01]), BIN, REACH_M)
    assert flat.start_W[2] >= C[2] + 0.008 - 1e-12


def test_a_push_with_no_room_that_way_turns_towards_the_centre_when_asked():
    """A part 6 cm from a wall with its neighbour on the centre's side: the spread pushes it towards
    the wall, where the sweep has 2.5 cm before the margin. With min_length_m the sweep turns
    towards the centre instead and is as long as asked for; without it, the plan is as it was."""
    half = 0.5 * BIN.inner_size_m
    target = C + [half[0] - 0.06, 0.0, 0.05]
    other = C + [half[0] - 0.10, 0.0, 0.04]
    short = plan_push(np.array([target, other]), np.array([0.02, 0.01]), BIN, REACH_M)
    assert short.direction_W[0] > 0.99 and short.length_m < 0.04
    turned = plan_push(np.array([target, other]), np.array([0.02, 0.01]), BIN, REACH_M, min_length_m=0.04)
    assert turned.direction_W[0] < -0.99 and np.isclose(turned.length_m, 0.07)
    assert np.allclose(turned.target_W, short.target_W)


def test_no_candidate_in_the_bin_gives_no_push():
    assert plan_push(np.array([C + [1.0, 0.0, 0.0]]), np.array([0.1]), BIN, REACH_M) is None


def test_the_jaws_face_the_push_with_the_smaller_wrist_turn():
    d = np.array([0.0, 1.0, 0.0])
    R = push_orientation(d, np.diag([1.0, -1.0, -1.0]))
    assert np.allclose(R[:, 2], [0, 0, -1]) and abs(abs(R[:, 0] @ d) - 1.0) < 1e-12
    assert np.isclose(np.linalg.det(R), 1.0)


class CrowdedCell(KinematicCell):
    """Vision finds no pose while two parts lie closer than ``crowd_m``; its candidates are the parts'
    tops. The closed jaws, swept low, carry along the parts they run into."""

    crowd_m = 0.05

    def vision(self, request_stamp_ns: int) -> VisionPose:
        in_bin = [p for p in self.parts if p is not self.held]
        crowded = any(np.linalg.norm(p["p_W"][:2] - q["p_W"][:2]) < self.crowd_m for p in in_bin for q in in_bin if p is not q)
        if not crowded:
            return super().vision(request_stamp_ns)
        hyps = [VisionHypothesis(None, 0.0, float(p["p_W"][2]), False, p["p_W"].copy(), "approach depth at or below eps_p")
                for p in in_bin]
        return VisionPose("no valid pose", request_stamp_ns, request_stamp_ns + 3 * 33_333_334, hypotheses=hyps,
                          reason="no hypothesis passed")

    def apply(self, out) -> None:
        before = self.X_WG(self.q)[:3, 3]
        super().apply(out)
        tcp = self.X_WG(self.q)[:3, 3]
        g = self.arm.cell.gripper.geometry
        if self.held is None and self.target_width <= g.gap_min_m:
            for p in self.parts:
                if np.linalg.norm(p["p_W"][:2] - tcp[:2]) < 0.02 and tcp[2] < p["p_W"][2]:
                    p["p_W"][:2] += (tcp - before)[:2]


def crowded_parts():
    x, y = C[0], C[1]
    return [(x, y, C[2] + 0.05, 0.05), (x + 0.035, y, C[2] + 0.04, 0.05)]


def test_after_no_pose_the_cell_pushes_the_pile_and_then_picks_it():
    ctl, cell, qs, events = run_cell(ControllerConfig(), crowded_parts(), max_steps=120000, make_cell=CrowdedCell)
    assert limit_violations(qs, 0.002, JointLimits.of(ctl.arm.params), tolerance=1e-2) == []
    pushes = [e for _, e in events if e.phase == "rearrange" and e.edge == "end"]
    assert len(pushes) >= 1 and all(e.detail.startswith("pushed") for e in pushes)
    assert ctl.counters["rearrangements"] == len(pushes)
    assert cell.placed == 2 and ctl.finish_reason == "bin empty"


def test_without_rearranging_the_same_pile_ends_at_once():
    ctl, cell, _, events = run_cell(ControllerConfig(max_rearrangements_in_row=0), crowded_parts(), make_cell=CrowdedCell)
    assert cell.placed == 0 and ctl.finish_reason.startswith("no graspable part")
    assert not any(e.phase == "rearrange" for _, e in events)


class HopelessCell(CrowdedCell):
    crowd_m = 10.0  # never a pose, however the parts move


def test_a_pile_ends_after_two_pushes_in_a_row_without_a_pose():
    cfg = ControllerConfig(max_rearrangements_in_row=2)
    ctl, cell, _, events = run_cell(cfg, crowded_parts(), max_steps=120000, make_cell=HopelessCell)
    assert ctl.counters["rearrangements"] == 2
    assert ctl.finish_reason.startswith("no graspable part") and ctl.finish_reason.endswith("after 2 pushes")
