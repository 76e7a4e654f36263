"""The known-part program's inner grasp against a kinematic stand-in: it goes into the bore with its
jaws closed, whatever state the jaws were left in (a push ends with them open: in the piston-rod
bins every approach after one came down with open jaws onto the rod's ring); a load heavier than one
part (a second rod hooked on the first) is set back instead of carried off; and a push through a
reply without a pose goes for a part not pushed yet before it goes for the preferred reason again;
jaws that open to less than a square hold in the bore gives let go before anything is lifted."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.known_part.grasp_pose import known_part_description
from services.estimation.primitives import grip
from services.estimation.programs.known_parts import inner_pick
from services.estimation.programs.unknown_objects import push_plan
from services.estimation.vision_link import VisionHypothesis, VisionPose
from tests.controller.test_cycle_logic import KinematicCell

CELL = load_cell()
C = CELL.bin.floor_centre_W


class _NoEstimation:
    """The transfer estimation's approach hooks, which these tests do not look at."""

    part = known_part_description("piston_rod")

    def reset(self) -> None: ...
    def begin_approach(self, frame) -> None: ...
    def approach_cycle(self, frame) -> bool:
        return False
    def add_rest(self, frame) -> None: ...


def test_the_inner_approach_closes_jaws_a_push_left_open():
    arm = ArmModel(CELL)
    cell = KinematicCell(arm, [])
    cfg = ControllerConfig()
    X_top = np.eye(4)
    X_top[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X_top[:3, 3] = (C[0], C[1], C[2] + 0.03)
    outcomes = []

    def program(ctl):
        yield from grip(ctl, "open")  # as a push leaves them
        outcomes.append((yield from inner_pick(ctl, _NoEstimation(), X_top)))
        return "done"

    ctl = Controller(arm, cfg, program, lockstep=True)
    g = CELL.gripper.geometry
    widths_below_pre = []
    for _ in range(20000):
        frame = cell.frame()
        out = ctl.on_frame(frame)
        cell.apply(out)
        tcp_z = cell.X_WG(cell.q)[2, 3]
        # on the way into the bore: below the pre-grasp pose, before the jaws open at the bottom
        if tcp_z < X_top[2, 3] + cfg.approach_clearance_m - 0.005 and not any(e.phase == "grasp" for e in out.events):
            widths_below_pre.append(cell.width)
        if out.finished or any(e.phase == "grasp" and e.edge == "start" for e in out.events):
            break
    assert widths_below_pre, "the arm never went down"
    assert max(widths_below_pre) <= g.gap_min_m + 1e-6, max(widths_below_pre)


class InnerGraspCell(KinematicCell):
    """Jaws that open inside a part's bore hold it (they stop at ``hold_width_m``, a square hold's
    25 mm by default), closing lets it go where it is."""

    hold_width_m = 0.025

    def apply(self, out) -> None:
        self.qd = (out.position_rad - self.q) / 2e-3
        self.q = out.position_rad.copy()
        g = self.arm.cell.gripper.geometry
        tcp = self.X_WG(self.q)[:3, 3]
        if out.gripper == "open":
            near = [p for p in self.parts if np.linalg.norm(p["p_W"][:2] - tcp[:2]) < 0.01 and tcp[2] < p["p_W"][2]]
            self.held = near[0] if near else None
            self.target_width = self.hold_width_m if self.held else g.gap_max_m
        elif out.gripper == "close":
            self.held = None
            self.target_width = g.gap_min_m
        self.width += np.clip(self.target_width - self.width, -0.004, 0.004)
        self.step += 1


def _run_inner_pick(cell, X_top, cfg=ControllerConfig()):
    outcomes = []

    def program(ctl):
        outcomes.append((yield from inner_pick(ctl, _NoEstimation(), X_top)))
        return "done"

    ctl = Controller(cell.arm, cfg, program, lockstep=True)
    tcp_z_at_release = []
    for _ in range(40000):
        out = ctl.on_frame(cell.frame())
        if out.gripper == "close" and cell.held is not None:
            tcp_z_at_release.append(cell.X_WG(cell.q)[2, 3])
        cell.apply(out)
        if out.finished:
            break
    return outcomes[0], tcp_z_at_release, ctl


def _X_top(z_above_floor_m: float) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = (C[0], C[1], C[2] + z_above_floor_m)
    return X


def test_two_hooked_rods_are_set_back_where_they_were_lifted():
    arm = ArmModel(CELL)
    X_top = _X_top(0.03)
    cell = InnerGraspCell(arm, [(C[0], C[1], C[2] + 0.03, 1.6)])  # two rods' mass on one bore
    (outcome, mass_kg, _), released_at_z, ctl = _run_inner_pick(cell, X_top)
    assert outcome.startswith("more than one part"), outcome
    assert mass_kg > 1.5
    assert cell.held is None and len(cell.parts) == 1
    # let go at the grasp height, not from the depart height
    assert released_at_z and abs(released_at_z[0] - (X_top[2, 3] - ctl.config.inner_grasp_depth_m)) < 0.002


def test_one_rod_is_held_and_carried():
    arm = ArmModel(CELL)
    cell = InnerGraspCell(arm, [(C[0], C[1], C[2] + 0.03, 0.8)])
    (outcome, mass_kg, _), _, _ = _run_inner_pick(cell, _X_top(0.03))
    assert outcome == "held" and abs(mass_kg - 0.8) < 0.01
    assert cell.held is not None


def test_jaws_that_open_short_of_a_square_hold_let_go_without_lifting():
    # a rod tilted in the pile, or shifted by a regrasp: the jaws catch its bore at 18 mm
    arm = ArmModel(CELL)
    cell = InnerGraspCell(arm, [(C[0], C[1], C[2] + 0.03, 0.8)])
    cell.hold_width_m = 0.018
    (outcome, _, _), released_at_z, ctl = _run_inner_pick(cell, _X_top(0.03))
    assert outcome.startswith("jaws off the bore's axis"), outcome
    assert cell.held is None and len(cell.parts) == 1
    # released in the bore, at the grasp height: nothing lifted
    assert released_at_z and abs(released_at_z[0] - (_X_top(0.03)[2, 3] - ctl.config.inner_grasp_depth_m)) < 0.002


def _ctl_stub():
    return SimpleNamespace(config=ControllerConfig(), arm=SimpleNamespace(cell=CELL))


def _reply(points, reasons, scores):
    hyps = [VisionHypothesis(None, s, float(p[2]), False, np.array(p, dtype=float), r) for p, r, s in zip(points, reasons, scores)]
    return VisionPose("no valid pose", 0, 0, hypotheses=hyps, reason="no hypothesis passed")


def test_a_push_prefers_the_reason_asked_for_until_that_part_was_pushed():
    tilted = (C[0] - 0.05, C[1], C[2] + 0.04)
    other = (C[0] + 0.06, C[1] + 0.03, C[2] + 0.03)
    reply = _reply([tilted, other], ["face tilted", "approach depth at or below eps_p"], [0.5, 0.9])
    prefer = lambda reason: reason.startswith("face tilted")  # noqa: E731
    first = push_plan(_ctl_stub(), reply, [], prefer)
    assert np.allclose(first.target_W, tilted)
    second = push_plan(_ctl_stub(), reply, [first.target_W], prefer)
    assert np.allclose(second.target_W, other)
