"""Algorithm 1 on the emulator's Kinect frames of each Fig. 8 pile type: collision-free poses inside
the bin, approach along the optical axis, approach depth above epsilon_p. A pile may hold nothing
graspable (large YCB objects, parts merged with their neighbours): of four seeded piles of each type,
at least half must give a pose, and every pose given must satisfy the checks."""
from __future__ import annotations

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.result import PoseStatus
from services.vision.engine import DepthSample, PoseRequest, VisionEngine
from sim import scenarios
from sim.config import EmulatorConfig
from sim.depth import DepthCamera

SEEDS = (1, 2, 3, 4)


def vision_on_three_frames(emu, camera, cell, gripper, grasp: GraspType = GraspType.OUTER):
    """Vision's reply to one request on the camera's first three frames of ``emu`` (both closed)."""
    engine = VisionEngine(cell, gripper)
    try:
        engine.submit(PoseRequest(0, grasp, 3, 0))
        for i in range(3):
            frame = camera.frame(emu.data, i, 17 * i, 33_333_334 * i)
            engine.add_frame(DepthSample(i, frame.stamp_ns, frame.depth_mm))
        (reply,) = engine.ready()
    finally:
        camera.close()
        emu.close()
    return reply.result


def first_pose(pile: str, seed: int, cell, gripper):
    emu = scenarios.build(pile, seed, EmulatorConfig(seed=seed), n_parts=8, depth="off")
    return vision_on_three_frames(emu, DepthCamera(emu.model, cell.camera, seed * 7919 + 11, cell.camera_zfar_m), cell, gripper)


@pytest.mark.parametrize("pile", ["identical_metal", "mixed_metal", "toys", "all_mixed"])
def test_poses_on_every_fig8_pile_type(pile):
    cell = load_cell()
    gripper = load_gripper()
    results = [first_pose(pile, seed, cell, gripper) for seed in SEEDS]
    assert all(r.status in (PoseStatus.POSE, PoseStatus.NO_VALID_POSE) for r in results), [r.reason for r in results]
    poses = [r.pose for r in results if r.status is PoseStatus.POSE]
    assert len(poses) >= len(SEEDS) // 2, [r.reason for r in results]
    for pose in poses:
        assert cell.bin.contains_xy(pose.X_WG[:3, 3])
        assert pose.d_a_m > gripper.epsilon_p_m
        np.testing.assert_allclose(pose.X_WG[:3, 2], [0.0, 0.0, -1.0], atol=0.02)  # approach along the optical axis


@pytest.mark.parametrize("seed", [0, 7])
@pytest.mark.parametrize("grasp", [GraspType.OUTER, GraspType.INNER])
def test_an_empty_bin_of_the_perturbed_emulator_is_seen_empty(seed, grasp):
    """The bin placed a millimetre off and the Kinect's flying pixels at the walls' edges put a ring
    of high pixels along the ROI's border; seeds 0 and 7 read "no hypothesis" instead of empty."""
    emu = scenarios.build("empty", seed, EmulatorConfig(seed=seed), depth="off")
    camera = emu.new_depth_camera()  # the Kinect as emulated: true intrinsics, correlated noise, edge artefacts
    result = vision_on_three_frames(emu, camera, load_cell(), load_gripper(), grasp)
    assert result.status is PoseStatus.BIN_EMPTY, result.reason
