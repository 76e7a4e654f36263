"""A pose the arm cannot reach is refused before any motion: no attempt is counted for it."""
from services.estimation.config import ControllerConfig

from tests.controller.test_cycle_logic import run_cell


def test_an_unreachable_pose_costs_no_attempt_and_a_run_of_them_ends_the_run():
    # 1.5 m out: beyond the arm's reach; the stand-in's vision offers it again and again
    ctl, cell, _, events = run_cell(ControllerConfig(max_consecutive_failures=3), [(1.5, 0.0, 0.09, 0.05)], max_steps=20000)
    starts = [e for _, e in events if e.phase == "attempt" and e.edge == "start"]
    skips = [e for _, e in events if e.phase == "skip"]
    assert starts == []
    assert len(skips) == 3 and all("unreachable" in e.detail for e in skips)
    assert ctl.counters.get("unreachable_poses") == 3
    assert "in a row" in ctl.finish_reason and cell.placed == 0
