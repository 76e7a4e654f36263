"""Kinect v1 depth model (sim/sensors/kinect.py): known statistics on analytic scenes."""

import numpy as np
import pytest

from binpick.geometry.camera import PinholeCamera
from sim.sensors.kinect import KinectDepthModel, KinectNoiseParams

CAM = PinholeCamera.kinect_v1()
FB = CAM.fx * 0.075  # f b in px * m


def plane(z_m: float) -> np.ndarray:
    return np.full(CAM.shape, z_m, dtype=np.float32)


def test_flat_plane_mean_std_and_quantisation():
    model = KinectDepthModel(CAM, seed=7)
    frames = np.stack([model.apply(plane(1.09), stamp_ns=0) for _ in range(1)] + [model.apply(plane(1.09), stamp_ns=k) for k in range(1, 4)])
    assert np.all(frames > 0)  # a flat plane in range is fully valid
    z = frames.astype(float) / 1000.0
    # mean: unbiased up to the mm rounding of the disparity levels (no drift at stamp 0..3 ns)
    assert abs(z.mean() - 1.09) < 0.0006
    # total axial noise 2 mm at 1.09 m
    assert 0.0018 < z.std() < 0.0022
    # values sit on 1/8 px disparity levels (up to the 0.5 mm rounding to integer mm)
    levels = FB / z.ravel()[::97] * 8.0
    assert np.max(np.abs(levels - np.rint(levels))) < 0.2
    # the depth step between neighbouring levels near 1.09 m is z^2 / (8 f b) = 3.4 mm
    vals = np.unique(frames)
    steps = np.diff(vals[(vals > 1080) & (vals < 1100)])
    assert np.all((steps >= 3) & (steps <= 4))
    assert np.isclose(1.09**2 / (8 * FB), 0.00336, atol=5e-5)


def test_axial_noise_grows_with_z_squared():
    model = KinectDepthModel(CAM, seed=1)
    s1 = (model.apply(plane(1.09), 0).astype(float) / 1000).std()
    s2 = (model.apply(plane(2.18), 0).astype(float) / 1000).std()
    assert 3.4 < s2 / s1 < 4.6  # (2.18 / 1.09)^2 = 4


def test_shadow_next_to_step_on_projector_side():
    params = KinectNoiseParams(lateral_sigma_px=0.0, edge_dropout_prob=0.0)
    model = KinectDepthModel(CAM, seed=2, params=params)
    z = plane(1.09)
    z[200:300, 300:400] = 1.0  # a box top 9 cm above the floor
    out = model.apply(z, 0)
    row = out[250]
    # projector on +x_C: floor pixel u is hidden when u - fb/1.09 > 300 - fb/1.0 + 0.5 px
    width = FB / 1.0 - FB / 1.09
    shadow_cols = [u for u in range(280, 300) if u - FB / 1.09 > 300 - FB / 1.0 + 0.5]
    assert len(shadow_cols) == int(np.floor(width - 0.5 + 1e-9)) or len(shadow_cols) == int(np.ceil(width - 0.5))
    assert np.all(row[shadow_cols] == 0)
    assert np.all(row[280 : shadow_cols[0]] > 0)
    assert np.all(row[300:420] > 0)  # the far side (away from the projector) has no shadow
    # mirrored projector: the shadow moves to the other side
    mirrored = KinectDepthModel(CAM, seed=2, params=KinectNoiseParams(projector_offset_x_m=-0.075, lateral_sigma_px=0.0, edge_dropout_prob=0.0))
    row_m = mirrored.apply(z, 0)[250]
    assert np.all(row_m[280:400] > 0)
    assert np.all(row_m[400:403] == 0)


def test_out_of_range_and_no_hit_are_invalid():
    model = KinectDepthModel(CAM, seed=3)
    z = plane(1.09)
    z[:, :100] = 0.3
    z[:, 100:200] = 4.5
    z[:, 200:250] = np.nan
    z[:, 250:300] = np.inf
    z[:, 300:350] = 0.0
    out = model.apply(z, 0)
    assert np.all(out[:, :349] == 0)  # column 349 may borrow its neighbour's depth (lateral jitter)
    assert np.mean(out[:, 360:] > 0) > 0.99


def test_edge_dropout_and_lateral_jitter_only_near_edges():
    model = KinectDepthModel(CAM, seed=4)
    z = plane(1.09)
    z[100:380, 100:540] = 1.0
    out = model.apply(z, 0)
    inner = out[110:370, 110:530]
    assert np.all(inner > 0)
    assert np.all(np.abs(inner.astype(float) - 1000) < 12)
    # some pixels on the box border (not the shadowed side) drop out, most survive
    border = np.concatenate([out[99:101, 120:520].ravel(), out[379:381, 120:520].ravel()])
    frac_invalid = np.mean(border == 0)
    assert 0.02 < frac_invalid < 0.5


def test_thermal_drift_is_a_deterministic_function_of_time():
    model = KinectDepthModel(CAM, seed=5)
    centre = np.array([319.5, 239.5])
    e0 = model.drift_depth_m(1.09, centre, 0)
    e20 = model.drift_depth_m(1.09, centre, int(20 * 60e9))
    assert e0 == 0.0
    assert 0.002 < abs(e20) < 0.008  # a few mm after 20 minutes
    # growing over minutes
    e1 = model.drift_depth_m(1.09, centre, int(60e9))
    assert abs(e1) < abs(e20)
    # the measured plane follows the prediction (mean over the centre region)
    out = model.apply(plane(1.09), int(20 * 60e9)).astype(float) / 1000
    assert abs(out[200:280, 280:360].mean() - (1.09 + e20)) < 0.0008
    # other seeds drift differently
    other = KinectDepthModel(CAM, seed=6).drift_depth_m(1.09, centre, int(20 * 60e9))
    assert other != e20


def test_determinism_per_seed_and_stamp():
    a = KinectDepthModel(CAM, seed=11)
    b = KinectDepthModel(CAM, seed=11)
    z = plane(1.09)
    z[200:300, 300:400] = 1.0
    fa = [a.apply(z, k * 33_333_333) for k in range(3)]
    fb = [b.apply(z, k * 33_333_333) for k in (2, 1, 0)][::-1]  # order of calls does not matter
    for x, y in zip(fa, fb):
        assert np.array_equal(x, y)
    assert not np.array_equal(fa[0], fa[1])  # fresh noise per frame
    assert not np.array_equal(fa[0], KinectDepthModel(CAM, seed=12).apply(z, 0))


def test_wrong_shape_is_refused():
    with pytest.raises(ValueError):
        KinectDepthModel(CAM, seed=0).apply(np.ones((10, 10), np.float32), 0)
