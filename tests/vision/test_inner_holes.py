"""Inner grasps in a pile: a bore, not a gap between parts. The jaws open only against walls they
can reach at the grip depth (a part seen through a bore is no wall), and the hole must be closed
across the jaws too (a slot between two parts is open there: the jaws would open fully), round, and
the part's face around it level within 20 deg (a bore, not a gap between rods), and a tilted face
is approached along its normal (the rod then hangs square in the jaws)."""
from dataclasses import replace

import numpy as np

from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box, Cylinder

from .helpers import kinect_frames, scene_depth

INNER = VisionParams(grasp=GraspType.INNER)


def _slot():
    """Two 20 mm bars side by side with a 40 mm gap between them: a hole along x only."""
    return [Box(0.0, -0.04, 0.0, 0.16, 0.04, 0.02), Box(0.0, 0.04, 0.0, 0.16, 0.04, 0.02)]


def test_a_slot_between_two_parts_gets_no_inner_grasp(cell_and_walls, gripper):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, _slot())
    for frames in ([depth], kinect_frames(cell, depth, seed=4)):
        res = GripperPoseEstimator(cell, gripper, INNER).compute(frames)
        assert res.pose is None, res.pose
        assert any(h.reason == "hole open across the jaws" for h in res.hypotheses), [h.reason for h in res.hypotheses]
    # the check is what refuses it: without it the jaws would open in the slot
    res = GripperPoseEstimator(cell, gripper, replace(INNER, inner_closed_hole=False)).compute([depth])
    assert res.status is PoseStatus.POSE and abs(res.pose.y_m) < 0.005


def test_a_part_seen_through_the_bore_is_no_wall(cell_and_walls, gripper):
    """A ring (46 mm bore, 20 mm high) on a 10 mm stand, and inside its bore a part whose top lies
    14 mm below the ring's (a rod seen through another's bore): the jaws, 12 mm down at the grip,
    pass over it and open against the ring."""
    cell, wall_h = cell_and_walls
    stand = Cylinder(0.03, 0.02, radius_m=0.036, height_m=0.01)
    ring = Cylinder(0.03, 0.02, radius_m=0.036, height_m=0.02, inner_radius_m=0.023, base_z_m=0.01)
    inside = Box(0.03 + 0.012, 0.02, 0.0, 0.014, 0.034, 0.006, base_z_m=0.01)  # off-centre, along one side of the bore
    depth, _ = scene_depth(cell, wall_h, [stand, ring, inside])
    res = GripperPoseEstimator(cell, gripper, INNER).compute([depth])
    assert res.status is PoseStatus.POSE, [h.reason for h in res.hypotheses]
    assert np.hypot(res.pose.x_m - 0.03, res.pose.y_m - 0.02) < 0.004
    assert abs(res.pose.z_m - 0.03) < 0.003
    assert res.pose.d_a_m > gripper.epsilon_p_m
    # every wall at any level (the paper's test): the part inside reads as the near wall of a hole
    # too narrow for the closed jaws, or pulls the centre off the bore's
    res_any = GripperPoseEstimator(cell, gripper, replace(INNER, inner_wall_level_max_m=float("inf"))).compute([depth])
    assert res_any.pose is None or np.hypot(res_any.pose.x_m - 0.03, res_any.pose.y_m - 0.02) > 0.004


def _emulator_pile_poses(seed: int, overrides_list: list[dict]) -> list[list[tuple[float, float] | None]]:
    """identical_metal pile ``seed`` (12 rods poured into the emulator's bin), vision's valid inner
    poses on its first three frames for each set of parameter overrides: the tilt (deg) of the
    bore each lies in and the angle (deg) between the pose's approach z_G and that bore's axis,
    None for one in no bore (within 8 mm). Judged from the emulator's truth."""
    from binpick.cell.cell import load_cell
    from binpick.cell.parts import load_part
    from services.vision.algorithm.params import service_params
    from services.vision.engine import VisionEngine
    from sim import scenarios
    from sim.config import EmulatorConfig

    cell, cad = load_cell(), load_part("piston_rod")
    emu = scenarios.build("identical_metal", seed, EmulatorConfig(depth=False, seed=seed), n_parts=12, depth="off")
    camera = emu.new_depth_camera()
    frames = []
    try:
        for i in range(3):
            for _ in range(17):
                emu.step(None)
            frames.append(camera.frame(emu.data, i, emu.step_index, emu.stamp_ns).depth_mm)
        truth = emu.last_output.truth
    finally:
        camera.close()
        emu.close()
    bores = [(X[:3, :3] @ b.centre_O + X[:3, 3], X[:3, :3] @ b.axis_O) for X in truth.X_WO.values() for b in cad.bores]

    def angle_deg(a, b) -> float:
        return float(np.degrees(np.arccos(min(1.0, abs(float(a @ b))))))

    out = []
    for overrides in overrides_list:
        est = VisionEngine(cell, cell.gripper.geometry, seed=seed).estimators[GraspType.INNER]
        est.params = replace(service_params(GraspType.INNER, seed), **overrides)
        est._use_cell(est.told_cell)
        grasps = []
        for h in (h for h in est.compute(frames).hypotheses if h.valid):
            d, k = min((np.linalg.norm(h.pose.X_WG[:2, 3] - c[:2]), k) for k, (c, _) in enumerate(bores))
            axis = bores[k][1]
            grasps.append((angle_deg(axis, np.array([0.0, 0.0, 1.0])), angle_deg(axis, h.pose.X_WG[:3, 2])) if d < 0.008 else None)
        out.append(grasps)
    return out


# the three checks of a hole's shape, off
ANY_HOLE = dict(inner_roundness_max_m=float("inf"), inner_surface_tilt_max_deg=float("inf"))


def test_inner_grasps_in_tilted_bores_come_down_along_the_bore_axis():
    """A rod held by the bore of a rod lying tilted, taken along the optical axis, hangs tilted in
    the jaws and reaches the feeder askew (1 of 8 such picks seated). Without the hole checks, pile
    seed 0 gives a pose in a bore tilted 21 deg beside two of 8 deg; seed 5 in bores tilted 23 and
    17 deg beside one of 8.5 deg. With them, bores up to 20 deg are kept and each approached along
    its own axis (the face's normal) within a degree and a half, where the tool leaning that way
    clears what the camera saw and could not see (one of seed 0's 8 deg bores is refused for the
    palm); along the optical axis (the paper's approach, kept for faces within 2 deg of level) it
    would lean from the bore's axis by the whole tilt."""
    vertical = dict(inner_align_min_deg=float("inf"), inner_surface_tilt_max_deg=10.0)
    for seed, kept in ((0, 1), (5, 2)):
        any_hole, production, along_optical_axis = _emulator_pile_poses(seed, [ANY_HOLE, {}, vertical])
        assert max(g[0] for g in any_hole if g is not None) > 19.0, (seed, any_hole)
        assert len(production) == kept and all(g is not None for g in production), (seed, production)
        assert all(tilt <= 21.0 and off_axis <= 1.5 for tilt, off_axis in production), (seed, production)
        assert along_optical_axis and all(off_axis > 7.0 for _, off_axis in along_optical_axis), (seed, along_optical_axis)
    assert any(tilt > 15.0 for tilt, _ in production)


def test_no_inner_grasp_in_a_gap_between_rods():
    """Pile seed 3 without the hole checks: two poses in no bore but in gaps closed by rods around
    them (the jaws would land on a rod beside the gap) and one in a bore tilted 19 deg; the gaps
    are not round, nor is the face around either one part's level face, and the palm leaning along
    the tilted bore's axis would meet a neighbour: with the checks, no pose."""
    any_hole, production = _emulator_pile_poses(3, [ANY_HOLE, {}])
    assert any_hole.count(None) == 2 and production == []


def test_hole_surface_tilt_of_a_tilted_plane_with_a_neighbour_in_the_ring():
    """The plane through a ring of a face tilted 12 deg about the camera's x axis, a quarter of the
    ring covered by a neighbour 30 mm higher, and 2 mm of noise: 12 deg within half a degree."""
    from services.vision.algorithm.footprint import JawScene
    from services.vision.algorithm.hole_tilt import hole_surface_normal_W, tilt_deg

    rng = np.random.default_rng(0)
    X, Y = np.meshgrid(np.arange(-0.05, 0.05, 0.0017), np.arange(-0.05, 0.05, 0.0017))
    X, Y = X.ravel().astype(np.float32), Y.ravel().astype(np.float32)
    depth = 1.0 + np.tan(np.radians(12.0)) * Y + rng.normal(0.0, 0.002, X.size)
    depth[(X > 0) & (Y > 0)] -= 0.03  # a neighbour lying on top of a quarter of the face
    scene = JawScene(X, Y, depth.astype(np.float32), X[:0], Y[:0])
    tilt = tilt_deg(hole_surface_normal_W(scene, (0.0, 0.0), 1.0, 0.02, np.diag([1.0, -1.0, -1.0]), 0.003, 0.012, 0.025))
    assert abs(tilt - 12.0) < 0.5
    assert hole_surface_normal_W(scene, (0.0, 0.0), 1.0, 0.2, np.eye(3), 0.003, 0.012, 0.025) is None
    assert np.isnan(tilt_deg(None))


def test_a_round_hole_measured_from_off_its_centre_is_round(gripper):
    """The widths of a 46 mm hole along and across the jaws through a point 15 mm off its centre
    differ by 11 mm (a chord, not the diameter); measured through its middle, found within a
    pixel of the centre, by less than a pixel."""
    from services.vision.algorithm.footprint import JawScene, _hole_middle

    X, Y = np.meshgrid(np.arange(-0.06, 0.06, 0.0017), np.arange(-0.06, 0.06, 0.0017))
    wall = (np.hypot(X, Y) >= 0.023) & (np.hypot(X, Y) <= 0.04)
    X, Y = X.astype(np.float32), Y.astype(np.float32)
    scene = JawScene(X.ravel(), Y.ravel(), np.ones(X.size, np.float32), X[wall], Y[wall], np.ones(int(wall.sum()), np.float32))
    assert _hole_middle(scene, (0.0, 0.015), 0.0, gripper, GraspType.INNER, 0.002, rounds=1)[1] > 0.008
    middle, out_of_round = _hole_middle(scene, (0.0, 0.015), 0.0, gripper, GraspType.INNER, 0.002)
    assert out_of_round < 0.0017 and np.hypot(*middle) < 0.0017
