"""Inner grasps in a pile: a bore, not a gap between parts. The jaws open only against walls they
can reach at the grip depth (a part seen through a bore is no wall), and the hole must be closed
across the jaws too (a slot between two parts is open there: the jaws would open fully)."""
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


def test_no_inner_grasp_in_the_bore_of_a_tilted_rod():
    """identical_metal pile seed 5 (12 rods poured into the emulator's bin): with the rim test off,
    two of its three poses lie in the bores of rods tilted 23 and 17 deg (a rod held so hangs
    tilted in the jaws: its grasp pose was not estimated, or it reached the feeder askew); with it
    (12 mm over a 46 mm bore: about 15 deg) only the 8.5 deg one is left. Judged from the
    emulator's truth."""
    from binpick.cell.cell import load_cell
    from binpick.cell.parts import load_part
    from services.vision.engine import VisionEngine
    from sim import scenarios
    from sim.config import EmulatorConfig

    cell, cad = load_cell(), load_part("piston_rod")
    emu = scenarios.build("identical_metal", 5, EmulatorConfig(depth=False, seed=5), n_parts=12, depth="off")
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
    bores = [(X[:3, :3] @ b.centre_O + X[:3, 3], np.degrees(np.arccos(min(1.0, abs((X[:3, :3] @ b.axis_O)[2])))))
             for X in truth.X_WO.values() for b in cad.bores]

    def tilts_of_bores_grasped(params):
        est = VisionEngine(cell, cell.gripper.geometry, seed=5).estimators[GraspType.INNER]
        est.params = params
        est._use_cell(est.told_cell)
        res = est.compute(frames)
        out = []
        for h in (h for h in res.hypotheses if h.valid):
            d, tilt = min((np.linalg.norm(h.pose.X_WG[:2, 3] - c[:2]), t) for c, t in bores)
            if d < 0.008:
                out.append(tilt)
        return out

    from services.vision.algorithm.params import service_params

    production = service_params(GraspType.INNER, 2)
    assert max(tilts_of_bores_grasped(replace(production, inner_rim_spread_max_m=float("inf")))) > 20.0
    kept = tilts_of_bores_grasped(production)
    assert all(t < 17.0 for t in kept), kept
