"""The feeder's chamfered pins: the surface follows the chamfer's cone (ray casts), and a rod dropped
off its seat by more than the pins' clearance slides down the chamfers and seats."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.mjcf.builder import FEEDER_PIN_CHAMFER_DEG, FEEDER_PIN_CHAMFER_M
from sim.parts import catalogue as cat
from sim.scenes import Q_PARK_RAD, pose_change

CFG = EmulatorConfig(depth=False, seed=2)


def test_pin_tips_follow_the_chamfer_cone():
    e = CellEmulator(CFG, parts=(), q_init_rad=np.array(Q_PARK_RAD), depth="off")
    fd = e.truth_cell.cell.feeder  # where the emulated feeder is (the cell file's, moved by the truth)
    top = fd.base_centre_F[2] + 0.5 * fd.base_size_m[2]
    c = min(FEEDER_PIN_CHAMFER_M, fd.pin_height_m - 0.002)
    slope = np.tan(np.deg2rad(FEEDER_PIN_CHAMFER_DEG))
    run = c / slope
    gid = np.zeros(1, np.int32)
    for centre, r in fd.pins:
        for rho in (r - run + 0.0003, r - 0.5 * run, r - 0.0003):
            p_F = np.array([centre[0] + rho, centre[1], 0.05])  # on a facet's mid-line
            p_W = fd.X_WF[:3, :3] @ p_F + fd.X_WF[:3, 3]
            dist = mujoco.mj_ray(e.model, e.data, p_W, np.array([0.0, 0.0, -1.0]), None, 1, -1, gid)
            height = 0.05 - dist - top
            assert abs(height - (fd.pin_height_m - slope * (rho - (r - run)))) < 1e-5
    e.close()


def test_rod_dropped_off_its_seat_slides_onto_the_pins():
    # (measured: a free rod dropped 3 mm off wedges between a 45 deg chamfer and the base; held parts
    # are guided further by the compliant place)
    probe = CellEmulator(CFG, parts=(), depth="off")
    X_WF = probe.truth_cell.cell.feeder.X_WF  # the emulated feeder's seat
    probe.close()
    for dy in (0.0025, -0.0025):
        X = X_WF.copy()
        X[1, 3] += dy        # beyond the pins' 1.5 mm clearance, within clearance + chamfer
        X[2, 3] += 0.0065    # just above the pins' tips
        e = CellEmulator(CFG, parts=(cat.piston_rod("rod").with_pose(X),), q_init_rad=np.array(Q_PARK_RAD), depth="off")
        for _ in range(250):
            o = e.step(None)
        dp, da = pose_change(X_WF, o.truth.X_WO["rod"])
        e.close()
        assert dp < 0.002 and da < 1.0, (dy, dp, da)
