"""The known-part program's inner grasp goes into the bore with its jaws closed, whatever state the
jaws were left in (a push ends with them open: in the piston-rod bins every approach after one came
down with open jaws onto the rod's ring), and a push through a reply without a pose goes for a part
not pushed yet before it goes for the preferred reason again."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.primitives import grip
from services.estimation.programs.known_parts import inner_pick
from services.estimation.programs.unknown_objects import push_plan
from services.estimation.vision_link import VisionHypothesis, VisionPose
from tests.controller.test_cycle_logic import KinematicCell

CELL = load_cell()
C = CELL.bin.floor_centre_W


class _NoEstimation:
    """The transfer estimation's approach hooks, which this test does not look at."""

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
