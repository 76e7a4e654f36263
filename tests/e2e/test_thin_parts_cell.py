"""Flat metal blanks lying on the bin floor, too thin for the paper's epsilon_p, are picked in the
lockstep cell: vision sends the jaws down to the floor, the controller lands them on it with its
contact watch and closes there. Judged from ground truth (the blanks end in the drop-off)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from experiments.evaluator import GraspEvaluator
from experiments.inproc_cell import InProcessCell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.programs.unknown_objects import unknown_objects
from services.vision.engine import VisionEngine
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.parts.catalogue import STEEL_KG_M3, box
from sim.scenes import Q_PARK_RAD


def _on_floor(part, x_m: float, y_m: float, yaw_rad: float, thickness_m: float, floor_z_m: float):
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    X = np.eye(4)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    X[:3, 3] = (x_m, y_m, floor_z_m + thickness_m / 2 + 0.0005)
    return part.with_pose(X)


@pytest.mark.slow
def test_flat_blanks_on_the_floor_are_picked():
    cell = load_cell()
    floor = cell.bin.floor_centre_W
    blanks = [
        _on_floor(box("plate_7mm", (0.07, 0.045, 0.007), STEEL_KG_M3, "metal_blank"), floor[0] - 0.05, floor[1] + 0.06, 0.5, 0.007, floor[2]),
        _on_floor(box("plate_10mm", (0.06, 0.035, 0.010), STEEL_KG_M3, "metal_blank"), floor[0] + 0.04, floor[1] - 0.06, -0.3, 0.010, floor[2]),
    ]
    emu = CellEmulator(replace(EmulatorConfig(depth=False), seed=3), parts=tuple(blanks), q_init_rad=np.array(Q_PARK_RAD), depth="off")
    cfg = ControllerConfig()
    ctl = Controller(ArmModel(cell), cfg, unknown_objects, lockstep=True)
    evaluator = GraspEvaluator(cell.bin, cell.dropoff)
    run = InProcessCell(emu, ctl, VisionEngine(cell, load_gripper(), n_frames=cfg.vision_frames, seed=3), on_step=evaluator.on_step)
    log = run.run(max_sim_s=40.0)
    run.close()
    s = evaluator.summary()
    grasps_to_floor = [e for _, e in log.events if e.phase == "approach" and e.edge == "end" and "contact: grasping" in e.detail]
    assert s["successes"] == 2, (s, log.finish_reason)
    assert evaluator._parts_in(cell.dropoff) == {"plate_7mm", "plate_10mm"}
    assert len(grasps_to_floor) >= 2  # both came down onto the floor and closed there
