"""Kinect depth through the emulator: optical z from MuJoCo's depth buffer, noise and quantisation on a
flat floor, calibration markers at their projected pixels, the 30 Hz schedule."""

from dataclasses import replace

import numpy as np
import pytest

from binpick.geometry.transforms import apply_X, inv_X
from sim.config import EmulatorConfig
from sim.depth import frame_step
from sim.emulator import CellEmulator
from sim.scenes import Q_PARK_RAD

CFG = EmulatorConfig(seed=2, perfect_calibration=True)


@pytest.fixture(scope="module")
def emu():
    e = CellEmulator(CFG, q_init_rad=np.array(Q_PARK_RAD))
    yield e
    e.close()


def _bin_floor_mask(e, margin_m=0.03):
    cam, X_CW = e.cell.camera, inv_X(e.truth_cell.X_WC)
    b = e.cell.bin
    hx, hy = 0.5 * b.inner_size_m - margin_m
    corners = b.floor_centre_W + np.array([[-hx, -hy, 0], [hx, hy, 0]])
    uv = cam.project(apply_X(X_CW, corners))
    u0, u1 = np.sort(uv[:, 0])
    v0, v1 = np.sort(uv[:, 1])
    return slice(int(np.ceil(v0)), int(v1)), slice(int(np.ceil(u0)), int(u1))


def test_depth_is_optical_z_on_planes(emu):
    z = emu._depth.render_true_m(emu.data)
    rows, cols = _bin_floor_mask(emu)
    floor = z[rows, cols]
    assert floor.size > 15000
    np.testing.assert_allclose(floor, 1.09, atol=2e-4)  # bin floor 1.09 m below the camera
    # The image corner sees the cell floor 1.14 m below the camera (a ray length would be 1.37 m).
    assert abs(z[2, 637] - 1.14) < 2e-4


def test_flat_floor_gives_the_kinect_noise_and_quantisation(emu):
    rows, cols = _bin_floor_mask(emu)
    kin = emu._depth.kinect
    frames = [kin.apply(emu._depth.render_true_m(emu.data), s * 33_333_333) for s in range(1, 4)]
    mm = np.stack([f[rows, cols] for f in frames]).astype(float)
    valid = mm > 0
    assert valid.mean() > 0.98
    z = mm[valid] / 1000.0
    # Values lie on the disparity grid z = f b / (n / 8), rounded to millimetres.
    fb8 = kin._fb * 8.0
    n = np.round(fb8 / z)
    np.testing.assert_allclose(z, np.round(fb8 / n * 1000.0) / 1000.0, atol=1.01e-3)
    assert len(np.unique(mm[valid])) < 40
    # Axial noise ~2 mm at 1.09 m around the true depth plus the model's drift.
    drift = kin.drift_depth_m(np.array(1.09), np.array([319.5, 239.5]), 33_333_333)
    assert abs(z.mean() - (1.09 + drift)) < 1.5e-3
    assert 0.0015 < z.std() < 0.0026


def test_markers_appear_at_their_projected_pixels(emu):
    z = emu._depth.render_true_m(emu.data)
    cam, X_CW = emu.cell.camera, inv_X(emu.truth_cell.X_WC)
    for m in emu.cell.markers:
        p_C = apply_X(X_CW, m.p_W)
        u, v = cam.project(p_C)
        ui, vi = int(round(u)), int(round(v))
        assert abs(z[vi, ui] - p_C[2]) < 2e-4
        top = np.abs(z - p_C[2]) < 1e-3
        row, col = np.nonzero(top[vi, :])[0], np.nonzero(top[:, ui])[0]
        row = row[np.abs(row - u) < 30]
        col = col[np.abs(col - v) < 30]
        # The disc of radius r spans 2 f r / z pixels, with fx and fy as the camera's.
        assert abs(len(row) - 2 * cam.fx * m.radius_m / p_C[2]) <= 2
        assert abs(len(col) - 2 * cam.fy * m.radius_m / p_C[2]) <= 2
        assert abs(0.5 * (row.min() + row.max()) - u) <= 1.0
        assert abs(0.5 * (col.min() + col.max()) - v) <= 1.0


def test_depth_schedule_is_30_hz_of_sim_time():
    steps = [frame_step(k, 500, 30) for k in range(31)]
    assert steps[:5] == [0, 17, 34, 50, 67] and steps[30] == 500
    e = CellEmulator(replace(CFG, seed=4), q_init_rad=np.array(Q_PARK_RAD))
    got = [0] if e.last_output.depth is not None else []
    for _ in range(100):
        o = e.step(None)
        if o.depth is not None:
            got.append(o.step)
            assert o.depth.stamp_ns == o.stamp_ns and o.depth.depth_mm.dtype == np.uint16
    assert got == [s for s in steps if s <= 100]
    e.close()


def test_async_and_process_depth_frames_equal_sync_frames():
    from sim.commands import Command, JointCommand
    from sim.scenes import hand_excitation

    runs = {}
    for mode in ("sync", "async", "process"):
        frames = []
        # depth_block: wait for the renderer instead of dropping a frame due while it is busy
        e = CellEmulator(replace(CFG, seed=9), q_init_rad=np.array(Q_PARK_RAD), depth=mode,
                         depth_sink=frames.append if mode != "sync" else None, depth_block=mode != "sync")
        q0 = e.last_output.robot.setpoint_rad.copy()
        got = []
        for n in range(40):
            q, qd = hand_excitation(q0, (n + 1) * e.cycle_s, amplitude_rad=(0.3, 0.3, 0.3))
            o = e.step(Command(JointCommand(e.step_index, q, qd)))
            if o.depth is not None:
                got.append(o.depth)
        e.close()  # waits for the frames in flight
        runs[mode] = got if mode == "sync" else list(frames)
    assert [f.step for f in runs["sync"]] == [17, 34]
    for mode in ("async", "process"):
        assert [f.step for f in runs[mode]] == [0, 17, 34]
        for a, b in zip(runs["sync"], runs[mode][1:]):
            assert a.stamp_ns == b.stamp_ns
            np.testing.assert_array_equal(a.depth_mm, b.depth_mm)


def test_a_frame_due_while_the_renderer_is_busy_is_dropped_not_queued():
    from sim.depth_process import DepthProcess

    frames = []
    e = CellEmulator(replace(CFG, seed=9), q_init_rad=np.array(Q_PARK_RAD), depth="off")
    proc = DepthProcess(e.model, e.cell.camera, seed=9, zfar_m=e.cell.camera_zfar_m, sink=frames.append)
    qpos = e.data.qpos.copy()
    assert proc.submit(qpos, 0, 0, 0)
    assert not proc.submit(qpos, 1, 17, 33_333_334)  # rendering takes milliseconds: frame 0 is still in flight
    assert proc.dropped == 1
    proc.close()  # waits for the frame in flight
    e.close()
    assert [f.frame_index for f in frames] == [0]
    assert len(proc.cam.age_s) == 1 and proc.cam.age_s[0] >= proc.cam.render_s[0] > 0.0


def test_a_dead_render_process_is_a_clear_error():
    from sim.commands import Command
    from sim.errors import SimError

    frames = []
    e = CellEmulator(replace(CFG, seed=9), q_init_rad=np.array(Q_PARK_RAD), depth="process", depth_sink=frames.append)
    worker = e._depth_worker
    worker._proc.kill()
    worker._proc.join(timeout=5.0)
    worker._thread.join(timeout=5.0)  # the receiver notices the end of the stream
    assert not worker.alive
    with pytest.raises(SimError, match="depth render process"):
        for _ in range(40):  # the next frame's submit raises
            e.step(Command(None, None))
    e.close()


def test_a_perturbed_camera_renders_what_its_truth_intrinsics_say():
    """The emulator's truth camera (principal point moved up to 2 px; seed 4 moves it by 1.9 and 1.8) describes its own images: each
    marker's disc is centred where the truth intrinsics project it, not where the nominal ones do."""
    e = CellEmulator(EmulatorConfig(seed=4), q_init_rad=np.array(Q_PARK_RAD))
    try:
        told, true = e.cell.camera, e.truth_cell.camera
        assert abs(true.cx - told.cx) > 0.5 and abs(true.cy - told.cy) > 0.5  # a seed that moves it
        z = e._depth.render_true_m(e.data)
        X_CW = inv_X(e.truth_cell.X_WC)
        for m in e.truth_cell.cell.markers:
            p_C = apply_X(X_CW, m.p_W)
            u, v = true.project(p_C)
            top = np.abs(z - p_C[2]) < 1e-3
            row = np.nonzero(top[int(round(v)), :])[0]
            col = np.nonzero(top[:, int(round(u))])[0]
            row, col = row[np.abs(row - u) < 30], col[np.abs(col - v) < 30]
            assert abs(0.5 * (row.min() + row.max()) - u) <= 0.6
            assert abs(0.5 * (col.min() + col.max()) - v) <= 0.6
    finally:
        e.close()
