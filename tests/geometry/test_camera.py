import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import X_WC_looking_down, apply_X, inv_X, make_X, rot_x, rot_z, yaw_of


def test_kinect_intrinsics_from_fov():
    cam = PinholeCamera.kinect_v1()
    assert cam.shape == (480, 640)
    assert np.isclose(cam.fx, 320 / np.tan(np.deg2rad(28.5)))
    assert np.isclose(cam.fy, 240 / np.tan(np.deg2rad(21.5)))
    assert (cam.cx, cam.cy) == (319.5, 239.5)
    # the image border (pixel edge) sits at half the field of view
    uv = cam.project(np.array([np.tan(np.deg2rad(28.5)), np.tan(np.deg2rad(21.5)), 1.0]))
    assert np.allclose(uv, [639.5, 479.5])


@settings(max_examples=50, deadline=None)
@given(
    u=st.floats(-0.5, 639.5), v=st.floats(-0.5, 479.5), z=st.floats(0.3, 5.0)
)
def test_project_unproject_roundtrip(u, v, z):
    cam = PinholeCamera.kinect_v1()
    p = cam.unproject(np.array([u, v]), z)
    assert np.isclose(p[2], z)
    assert np.allclose(cam.project(p), [u, v], atol=1e-9)


def test_rays_match_unproject_and_pixel_scale():
    cam = PinholeCamera.kinect_v1()
    rays = cam.rays_C()
    assert rays.shape == (480, 640, 3)
    depth = np.full((480, 640), 1.09)
    pts = cam.depth_to_points_C(depth)
    assert np.allclose(pts[100, 200], cam.unproject(np.array([200.0, 100.0]), 1.09))
    # adjacent pixels are depth / f apart (intercept theorem)
    assert np.isclose(pts[0, 1, 0] - pts[0, 0, 0], 1.09 / cam.fx)
    assert np.isclose(cam.pixel_scale_m(1.09), 1.09 * 0.5 * (1 / cam.fx + 1 / cam.fy))


def test_transforms():
    rng = np.random.default_rng(3)
    R = rot_z(0.3) @ rot_x(-1.1)
    X_AB = make_X(R, [0.1, -0.2, 0.5])
    p_B = rng.normal(size=(5, 3))
    p_A = apply_X(X_AB, p_B)
    assert np.allclose(apply_X(inv_X(X_AB), p_A), p_B)
    assert np.allclose(inv_X(X_AB) @ X_AB, np.eye(4))
    assert np.isclose(yaw_of(rot_z(0.7)), 0.7)
    X_WC = X_WC_looking_down([0.0, 0.0, 1.09])
    # a point 1.09 m in front of the camera is on the floor below it
    assert np.allclose(apply_X(X_WC, [0.0, 0.0, 1.09]), [0.0, 0.0, 0.0])
    # image right = +x_W, image down = -y_W
    assert np.allclose(apply_X(X_WC, [1.0, 1.0, 1.09]), [1.0, -1.0, 0.0])
    assert np.isclose(np.linalg.det(X_WC[:3, :3]), 1.0)
