"""Algorithm 1 on the emulator's Kinect frames of each Fig. 8 pile type: a collision-free pose is
found in every pile, inside the bin, with the approach depth above epsilon_p."""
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


@pytest.mark.parametrize("pile", ["identical_metal", "mixed_metal", "toys", "all_mixed"])
def test_a_pose_on_every_fig8_pile(pile):
    cell = load_cell()
    gripper = load_gripper()
    emu = scenarios.build(pile, 2, EmulatorConfig(seed=2), n_parts=8, depth="off")
    camera = DepthCamera(emu.model, cell.camera, 2 * 7919 + 11, cell.camera_zfar_m)
    engine = VisionEngine(cell, gripper)
    try:
        engine.submit(PoseRequest(0, GraspType.OUTER, 3, 0))
        for i in range(3):
            frame = camera.frame(emu.data, i, 17 * i, 33_333_334 * i)
            engine.add_frame(DepthSample(i, frame.stamp_ns, frame.depth_mm))
        (reply,) = engine.ready()
    finally:
        camera.close()
        emu.close()
    result = reply.result
    assert result.status is PoseStatus.POSE, result.reason
    p = result.pose.X_WG[:3, 3]
    assert cell.bin.contains_xy(p)
    assert result.pose.d_a_m > gripper.epsilon_p_m
    np.testing.assert_allclose(result.pose.X_WG[:3, 2], [0.0, 0.0, -1.0], atol=0.02)  # approach along the optical axis
