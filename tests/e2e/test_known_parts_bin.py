"""Rod after rod: the known-part program picks two piston rods lying apart in the bin, in the
lockstep cell with every perturbation of the emulator on, and places both on the feeder (its
shuttle takes each away once it rests there). The second pick needs the vision request that goes
out after the first (the arm stays in the camera's view until the switch; before, the program then
waited for a reply it had never asked for)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.cell.parts import load_part
from experiments.piston_rods import EMULATOR_CONFIG, FEEDER_DWELL_S, run_known_parts
from services.estimation.config import ControllerConfig
from sim.emulator import CellEmulator
from sim.parts import catalogue
from sim.scenes import Q_PARK_RAD


def _flat_rod(name: str, x_m: float, y_m: float, yaw_rad: float, cell):
    cad = load_part("piston_rod")
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    X = np.eye(4)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    floor = cell.bin.floor_centre_W
    X[:3, 3] = (floor[0] + x_m, floor[1] + y_m, floor[2] + 0.0105)
    return catalogue.piston_rod(name, cad).with_pose(X)


@pytest.mark.slow
@pytest.mark.long  # about a minute: with the long end-to-end checks in .ci/run
def test_two_rods_are_picked_one_after_the_other_and_both_reach_the_feeder():
    cell = load_cell()
    rods = (_flat_rod("rod_a", -0.09, 0.05, 0.4, cell), _flat_rod("rod_b", 0.02, -0.07, -2.5, cell))
    emu = CellEmulator(replace(EMULATOR_CONFIG, seed=7), parts=rods, q_init_rad=np.array(Q_PARK_RAD), depth="off",
                       feeder_dwell_s=FEEDER_DWELL_S)
    result = run_known_parts(emu, ControllerConfig(), seed=7)
    assert len(result["picks"]) == 2, result
    assert {p["rod"] for p in result["picks"]} == {"rod_a", "rod_b"}
    assert all(p["outcome"].startswith("placed") and p["taken_by_feeder"] for p in result["picks"]), result["picks"]
    assert result["taken_by_feeder"] == 2 and result["rods_left_in_bin"] == 0
    assert result["finish"].startswith("bin empty"), result["finish"]
    assert all(p["physically_inconsistent_used"] == 0 for p in result["picks"])
