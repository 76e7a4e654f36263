"""The held part's centre of mass from the wrench it adds (c x f at rest), and the drop pose that puts
that centre, not the gripper axis, above the drop position."""
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.programs.unknown_objects import DROP_PATTERN, com_offset_S, drop_joints, dropoff_pose

coord = st.floats(-0.15, 0.15)


@settings(max_examples=50, deadline=None)
@given(coord, coord, coord, st.floats(0.04, 2.0))
def test_com_across_the_force_recovered_exactly(cx, cy, cz, mass_kg):
    c = np.array([cx, cy, cz])
    f = mass_kg * np.array([0.0, 0.0, 9.81])  # gripper pointing down: the sensor holds the part up along z_S
    tau = np.cross(c, f)
    assert np.allclose(com_offset_S(f, tau), [cx, cy, 0.0], atol=1e-12)


def test_light_load_gives_no_offset():
    assert np.allclose(com_offset_S(np.array([0.0, 0.0, 0.1]), np.array([0.01, 0.0, 0.0])), 0.0)


def test_drop_pose_puts_the_centre_of_mass_above_the_drop_position():
    cell = load_cell()
    arm = ArmModel(cell)
    ctl = SimpleNamespace(arm=arm, config=ControllerConfig())
    q_seed = arm.ik_gripper(dropoff_pose(ctl), np.array(arm.params.q_home_rad, float))
    c_S = np.array([0.06, -0.03, 0.0])  # a rod held 67 mm from its centre of mass
    for i in range(len(DROP_PATTERN)):
        target = dropoff_pose(ctl, i)[:3, 3]
        q = drop_joints(ctl, i, c_S, q_seed)
        X_WS = arm.X_WS(q)
        com_W = X_WS[:3, :3] @ c_S + X_WS[:3, 3]
        assert np.allclose(com_W[:2], target[:2], atol=1e-6)
        assert np.isclose(arm.X_WG(q)[2, 3], target[2], atol=1e-6)
        assert np.allclose(arm.X_WG(q)[:3, 2], [0, 0, -1], atol=1e-6)
    # without an offset the plain drop pose
    q0 = drop_joints(ctl, 3, np.zeros(3), q_seed)
    assert np.allclose(arm.X_WG(q0)[:3, 3], dropoff_pose(ctl, 3)[:3, 3], atol=1e-6)


def test_depart_lifts_the_lowest_possible_part_point_over_the_bin_walls():
    from services.estimation.programs.unknown_objects import depart_pose, grasp_depth_m

    cell = load_cell()
    ctl = SimpleNamespace(arm=SimpleNamespace(cell=cell), config=ControllerConfig())
    box = cell.bin
    wall_top = box.floor_centre_W[2] + box.wall_height_m
    for z_top, d_a in ((0.07, 0.015), (0.09, 0.03), (0.16, 0.05), (0.30, 0.05)):
        X = np.eye(4)
        X[:3, 3] = [0.36, 0.0, z_top]
        Xd = depart_pose(ctl, X, d_a)
        lift = Xd[2, 3] - (z_top - grasp_depth_m(ctl, d_a))
        # a part reaching from the jaws down to the floor ends above the walls by the clearance
        assert box.floor_centre_W[2] + lift >= wall_top + ctl.config.wall_clearance_m - 1e-12
        assert Xd[2, 3] >= z_top + ctl.config.approach_clearance_m - 1e-12
        assert np.allclose(Xd[:2, 3], X[:2, 3]) and np.allclose(Xd[:3, :3], X[:3, :3])


def test_a_part_held_off_its_centre_is_released_low_enough_for_its_far_end():
    from services.estimation.programs.unknown_objects import release_height_m

    cell = load_cell()
    cfg = ControllerConfig()
    ctl = SimpleNamespace(arm=SimpleNamespace(cell=cell), config=cfg)
    # held at its centre: lowered only to the clearance (the jaws never below it)
    assert np.isclose(release_height_m(ctl, np.zeros(3)), cfg.release_clearance_m)
    # a rod held 40 mm from its centre hangs up to 80 mm below the jaws
    assert np.isclose(release_height_m(ctl, np.array([0.0, 0.04, 0.0])), 0.08 + cfg.release_clearance_m)
    # never above the usual release height
    assert np.isclose(release_height_m(ctl, np.array([0.3, 0.0, 0.0])), cfg.dropoff_height_m)

