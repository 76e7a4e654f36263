"""The feeder's shuttle: a rod at rest on the feeder is taken (its pose then recorded for the
evaluator) and leaves the scene; a rod in the bin, or one the shuttle is not asked for, stays."""
import numpy as np

from binpick.cell.cell import load_cell
from binpick.cell.parts import load_part
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.parts import catalogue
from sim.scenes import Q_PARK_RAD

CFG = EmulatorConfig(depth=False, seed=5)


def _rods(cell):
    cad = load_part("piston_rod")
    X_seat = cell.feeder.X_WF.copy()
    X_seat[2, 3] += 0.002  # released just above its seat: it drops onto the pins and rests
    X_bin = np.eye(4)
    X_bin[:3, 3] = cell.bin.floor_centre_W + np.array([-0.04, 0.0, 0.0105])
    return (catalogue.piston_rod("on_feeder", cad).with_pose(X_seat), catalogue.piston_rod("in_bin", cad).with_pose(X_bin))


def _run(dwell_s, seconds):
    cell = load_cell()
    emu = CellEmulator(CFG, parts=_rods(cell), q_init_rad=np.array(Q_PARK_RAD), depth="off", feeder_dwell_s=dwell_s)
    stamps = []
    for _ in range(int(seconds / emu.cycle_s)):
        out = emu.step(None)
        stamps.append((out.stamp_ns, dict(out.truth.feeder_taken)))
    X_WF = emu.truth_cell.cell.feeder.X_WF
    emu.close()
    return out.truth, stamps, X_WF, cell


def test_a_rod_at_rest_on_the_feeder_is_taken_after_the_dwell_and_leaves_the_scene():
    truth, stamps, X_WF, cell = _run(dwell_s=0.5, seconds=1.5)
    assert set(truth.feeder_taken) == {"on_feeder"}
    taken_at = next(t for t, taken in stamps if taken)
    assert taken_at >= 0.5e9  # not before it has rested for the dwell
    # the pose recorded is where it rested: on the (true) feeder's seat, within a millimetre
    X = truth.feeder_taken["on_feeder"]
    assert np.linalg.norm(X[:3, 3] - X_WF[:3, 3]) < 1e-3
    # and it is gone: far outside the cell, held still there
    assert np.linalg.norm(truth.X_WO["on_feeder"][:3, 3] - X_WF[:3, 3]) > 10.0
    assert abs(truth.X_WO["on_feeder"][2, 3] - 5.0) < 0.01
    # the rod in the bin stays where it lies
    assert np.linalg.norm(truth.X_WO["in_bin"][:3, 3] - (cell.bin.floor_centre_W + np.array([-0.04, 0.0, 0.0105]))) < 0.005


def test_without_a_shuttle_the_feeder_keeps_what_is_placed():
    truth, _, X_WF, _ = _run(dwell_s=None, seconds=1.0)
    assert truth.feeder_taken == {}
    assert np.linalg.norm(truth.X_WO["on_feeder"][:3, 3] - X_WF[:3, 3]) < 2e-3
