"""Friction grasps: held well does not slip, held at its tip does, an inner grasp in a bore stays put.

Excitation: 2 s of sinusoids on the three hand joints (0.3 rad, 1.0/1.2/1.1 Hz), gripper pointing
down at the home pose. Creep = the largest change of the part's pose in the gripper frame, X_GO,
over the excitation, from its value after the grasp has settled.
"""

import numpy as np

from binpick.cell.parts import load_part
from binpick.geometry.transforms import inv_X, rot_x
from sim.config import EmulatorConfig
from sim.parts import catalogue as cat
from sim.scenes import excite, held_part_emulator, pose_change

CFG = EmulatorConfig(depth=False, seed=3)


def _creep(part, X_GO, gap_m, inner):
    e = held_part_emulator(part, X_GO, gap_m, inner, CFG)
    assert e.last_output.truth.grasped == part.name
    X0 = e.last_output.truth.X_GO
    worst_mm, worst_deg = 0.0, 0.0
    for o in excite(e, 2.0):
        X = inv_X(o.truth.X_WG) @ o.truth.X_WO[part.name]
        dp, da = pose_change(X0, X)
        worst_mm, worst_deg = max(worst_mm, dp * 1e3), max(worst_deg, da)
    e.close()
    return worst_mm, worst_deg


def test_block_held_at_its_centre_does_not_slip():
    X_GO = np.eye(4)
    X_GO[2, 3] = -0.025  # 25 mm deep between the jaws
    mm, deg = _creep(cat.box("block", (0.03, 0.04, 0.06), cat.STEEL_KG_M3, "metal_blank"), X_GO, 0.03, False)
    assert mm < 0.5 and deg < 0.2, (mm, deg)


def test_bar_held_at_its_tip_slips():
    # A 0.2 m steel bar along y_G whose end overlaps the 16 mm wide jaws by 3 mm.
    X_GO = np.eye(4)
    X_GO[:3, :3] = rot_x(np.pi / 2)
    X_GO[1, 3] = 0.008 - 0.003 + 0.1
    X_GO[2, 3] = -0.012
    mm, deg = _creep(cat.cylinder("bar", 0.01, 0.2, cat.STEEL_KG_M3, "metal_blank"), X_GO, 0.02, False)
    assert deg > 10.0, (mm, deg)


def test_piston_rod_inner_grasp_in_its_bore_stays_put():
    cad = load_part("piston_rod")
    big = cad.bores[0]
    X_GO = np.eye(4)
    X_GO[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # x_O along y_G
    X_GO[2, 3] = -0.012  # jaw tips 2 mm below the rod's lower face
    # Open until the jaws' outer corners touch the bore: (gap/2 + t)^2 + (w/2)^2 = r^2.
    r, t, w = 0.5 * big.diameter_m, 0.008, 0.016
    gap = 2.0 * (np.sqrt(r * r - (w / 2) ** 2) - t)
    mm, deg = _creep(cat.piston_rod("rod", cad), X_GO, gap, True)
    assert mm < 0.5 and deg < 0.2, (mm, deg)


def test_jaws_opening_inside_the_bore_pick_up_the_rod():
    from sim.commands import Command, GripperCommand, JointCommand
    from sim.emulator import CellEmulator
    from sim.scenes import gripper_pose_at

    cad = load_part("piston_rod")
    e0 = CellEmulator(CFG)
    q = e0.last_output.robot.setpoint_rad.copy()
    X_WG = gripper_pose_at(q, CFG)
    # The closed jaws reach 20 mm into the bore of a rod that is let go at step 0.
    X_GO = np.eye(4)
    X_GO[2, 3] = -0.010
    e = CellEmulator(CFG, parts=(cat.piston_rod("rod", cad).with_pose(X_WG @ X_GO),), gripper_closed=True,
                     initial_gap_m=cad.bores[0].diameter_m - 0.035)
    for _ in range(150):
        o = e.step(Command(JointCommand(e.step_index, q), GripperCommand(close=False)))
    assert o.truth.grasped == "rod"
    r, t, w = 0.5 * cad.bores[0].diameter_m, 0.008, 0.016
    assert abs(o.gripper.width_m - 2.0 * (np.sqrt(r * r - (w / 2) ** 2) - t)) < 1e-3
    assert o.gripper.phase == "open"
    # It drops during the valve delay (about 10 mm), then hangs from the jaws, still on them.
    z = (inv_X(o.truth.X_WG) @ o.truth.X_WO["rod"])[2, 3]
    assert -0.010 < z < 0.008
