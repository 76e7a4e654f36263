"""Outer grasps across a hollow (hollow.py, VisionParams.max_hollow_between_jaws_m): jaws closing on
a ring across its bore touch two separate walls; known answers on point sets and on analytic depth
images of a flat ring (outer 36 mm, bore 22 mm, 20 mm thick: a piston rod's small end) on the floor.

At the ring's centre every closing line crosses the bore: the centre line along a 22 mm chord, the
lines at +-jaw_width / 4 = 4 mm across it along 2 sqrt(11^2 - 4^2) = 20.5 mm chords (the median of
the three is reported)."""

import numpy as np
import pytest

from services.vision.algorithm.hollow import HOLLOW_REASON, hollow_between_jaws_m, longest_enclosed_hollow_m
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box, Cylinder

from .collision_check import collisions
from .helpers import kinect_frames, scene_depth

Z_TOP = 1.0  # depth of the grasped surface (m) in the point-set tests
R_OUT, R_BORE, THICK = 0.018, 0.011, 0.020
CHORD_4MM = 2.0 * np.sqrt(R_BORE**2 - 0.004**2)


def _grid(half_m: float = 0.06, step_m: float = 0.0005):
    a = np.arange(-half_m, half_m + step_m / 2, step_m, dtype=np.float32)
    X, Y = np.meshgrid(a, a)
    return X.ravel(), Y.ravel()


def _ring_depth(X, Y, bore: bool = True):
    r = np.hypot(X, Y)
    solid = (r <= R_OUT) & ((r >= R_BORE) if bore else True)
    return np.where(solid, Z_TOP, Z_TOP + THICK).astype(np.float32)


def test_longest_enclosed_run_known_answers():
    rho = np.arange(10, dtype=float) * 0.001
    # hollow at indices 3..5, solid on both sides: from midway 2|3 to midway 5|6 = 3 mm
    h = np.array([0, 0, 0, 1, 1, 1, 0, 0, 0, 0], dtype=bool)
    assert longest_enclosed_hollow_m(rho, h) == pytest.approx(0.003)
    # a run reaching either end is no gap between two walls (the part's own edge)
    assert longest_enclosed_hollow_m(rho, np.array([1, 1, 1, 0, 0, 0, 0, 0, 0, 0], dtype=bool)) == 0.0
    assert longest_enclosed_hollow_m(rho, np.array([0, 0, 0, 0, 0, 0, 1, 1, 1, 1], dtype=bool)) == 0.0
    # of two enclosed runs the longer one; all solid: none
    assert longest_enclosed_hollow_m(rho, np.array([0, 1, 0, 0, 1, 1, 1, 1, 0, 0], dtype=bool)) == pytest.approx(0.004)
    assert longest_enclosed_hollow_m(rho, np.zeros(10, dtype=bool)) == 0.0


def test_ring_across_its_bore_shows_the_chord(gripper):
    """Jaws closing along x at the ring's centre, contacts at +-18 mm: the hollow is the bore's chord
    (median of the three lines: the 4 mm-off ones, 20.5 mm); a disc of the same outline has none;
    a limit deeper than the bore's floor sees none either."""
    X, Y = _grid()
    band = 0.0004
    ring = hollow_between_jaws_m(X, Y, _ring_depth(X, Y), (0.0, 0.0), 0.0, (R_OUT, R_OUT), Z_TOP + 0.008, gripper, band)
    assert ring == pytest.approx(CHORD_4MM, abs=0.001)
    disc = hollow_between_jaws_m(X, Y, _ring_depth(X, Y, bore=False), (0.0, 0.0), 0.0, (R_OUT, R_OUT), Z_TOP + 0.008, gripper, band)
    assert disc == 0.0
    assert hollow_between_jaws_m(X, Y, _ring_depth(X, Y), (0.0, 0.0), 0.0, (R_OUT, R_OUT), Z_TOP + THICK, gripper, band) == 0.0
    # any closing angle through the centre crosses the bore alike
    turned = hollow_between_jaws_m(X, Y, _ring_depth(X, Y), (0.0, 0.0), np.deg2rad(37.0), (R_OUT, R_OUT), Z_TOP + 0.008, gripper, band)
    assert turned == pytest.approx(CHORD_4MM, abs=0.001)


def test_two_bars_with_a_gap_and_a_sloping_edge(gripper):
    """Two 10 mm bars 12 mm apart across the closing direction: the 12 mm gap between them. A single
    bar whose far side slopes down below the limit up to the contact: no gap (not enclosed)."""
    X, Y = _grid()
    bars = (np.abs(Y) <= 0.02) & (np.abs(np.abs(X) - 0.011) <= 0.005)
    D = np.where(bars, Z_TOP, Z_TOP + 0.03).astype(np.float32)
    gap = hollow_between_jaws_m(X, Y, D, (0.0, 0.0), 0.0, (0.016, 0.016), Z_TOP + 0.008, gripper, 0.0004)
    assert gap == pytest.approx(0.012, abs=0.001)
    # tilted bar: top at x = -16 mm, 12 mm lower at x = +16 mm (the contact)
    slope = np.where((np.abs(Y) <= 0.02) & (np.abs(X) <= 0.016), Z_TOP + (X + 0.016) * (0.012 / 0.032), Z_TOP + 0.03).astype(np.float32)
    assert hollow_between_jaws_m(X, Y, slope, (0.0, 0.0), 0.0, (0.016, 0.016), Z_TOP + 0.008, gripper, 0.0004) == 0.0


RING = Cylinder(0.02, -0.01, R_OUT, THICK, R_BORE)
DISC = Cylinder(0.02, -0.01, R_OUT, THICK)
# a lone ring's strongest maximum of C lies at its centre, on the bore's floor: the paper's region
# grown there is the floor (wider than the open jaws); the snap moves the hypothesis onto the ring
SNAP = dict(snap_radius_m=0.015)
ON = VisionParams(max_hollow_between_jaws_m=0.010, **SNAP)


@pytest.mark.parametrize("noise_seed", [None, 3])
def test_ring_on_the_floor_is_refused_across_its_bore(cell_and_walls, gripper, noise_seed):
    """With the option on every hypothesis on the ring is refused for the hollow (every angle through
    its centre crosses the bore); with it off the ring has a pose at its centre (the paper's)."""
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [RING])
    frames = [depth] if noise_seed is None else kinect_frames(cell, depth, seed=noise_seed)
    off = GripperPoseEstimator(cell, gripper, VisionParams(**SNAP)).compute(frames)
    assert off.status is PoseStatus.POSE
    assert np.hypot(off.pose.x_m - RING.x_m, off.pose.y_m - RING.y_m) < 0.003
    on = GripperPoseEstimator(cell, gripper, ON).compute(frames)
    assert on.status is PoseStatus.NO_VALID_POSE
    hollow = [h for h in on.hypotheses if h.reason.startswith(HOLLOW_REASON)]
    assert hollow, [h.reason for h in on.hypotheses]
    # the reported length is the bore's chord (within a pixel, ~1.8 mm)
    lengths = [float(h.reason.split(": ")[1].split(" mm")[0]) / 1000.0 for h in hollow]
    assert max(lengths) == pytest.approx(CHORD_4MM, abs=0.003)
    # longer than the bore: the check lets it pass again, the same pose as with the option off
    loose = GripperPoseEstimator(cell, gripper, VisionParams(max_hollow_between_jaws_m=0.025, **SNAP)).compute(frames)
    assert loose.status is PoseStatus.POSE and np.array_equal(loose.pose.X_WG, off.pose.X_WG)


@pytest.mark.parametrize("noise_seed", [None, 3])
def test_solid_disc_and_bar_are_grasped_alike_with_the_option(cell_and_walls, gripper, noise_seed):
    """A solid disc of the ring's outline and a 36 x 20 mm bar: the same pose with the option on and off."""
    cell, wall_h = cell_and_walls
    for part in (DISC, Box(-0.03, 0.02, 0.4, 0.060, 0.036, THICK)):
        depth, shapes = scene_depth(cell, wall_h, [part])
        frames = [depth] if noise_seed is None else kinect_frames(cell, depth, seed=noise_seed)
        off = GripperPoseEstimator(cell, gripper, VisionParams(**SNAP)).compute(frames)
        on = GripperPoseEstimator(cell, gripper, ON).compute(frames)
        assert off.status is PoseStatus.POSE and on.status is PoseStatus.POSE
        assert np.array_equal(on.pose.X_WG, off.pose.X_WG) and on.pose.d_a_m == off.pose.d_a_m
        assert not any(h.reason.startswith(HOLLOW_REASON) for h in on.hypotheses)
        assert collisions(on.pose, gripper, shapes, tol_m=0.001 if noise_seed is None else 0.004, grasped=[part]) == []


def test_rod_is_grasped_on_the_shank_not_across_the_small_end(cell_and_walls, gripper):
    """A small-end ring (36 / 22 mm, 20 mm) with a 20 mm wide, 14 mm high shank running 80 mm from it
    along -x (default parameters otherwise): with the option off the first pose is at the ring's
    centre, its closing line across the bore; with it on the ring is refused and the pose is on the
    shank, closing across it (along y)."""
    cell, wall_h = cell_and_walls
    ring = Cylinder(0.06, 0.0, R_OUT, THICK, R_BORE)
    shank = Box(0.06 - R_OUT + 0.002 - 0.04, 0.0, 0.0, 0.080, 0.020, 0.014)
    depth, shapes = scene_depth(cell, wall_h, [ring, shank])
    off = GripperPoseEstimator(cell, gripper, VisionParams()).compute([depth])
    assert off.status is PoseStatus.POSE and np.hypot(off.pose.x_m - ring.x_m, off.pose.y_m - ring.y_m) < 0.003
    on = GripperPoseEstimator(cell, gripper, VisionParams(max_hollow_between_jaws_m=0.010)).compute([depth])
    assert on.status is PoseStatus.POSE, [h.reason for h in on.hypotheses]
    p = on.pose
    assert shank.x_m - 0.04 < p.x_m < ring.x_m - R_OUT and abs(p.y_m) < 0.003
    assert abs(abs(np.sin(p.phi_rad)) - 1.0) < 0.01  # closing along y_W, across the shank
    assert collisions(p, gripper, shapes, tol_m=0.001, grasped=[shank]) == []
    assert not on.hypotheses[0].valid
    # the ring's hypothesis (first evaluated) gets its pose from the 4 mm region (the ring without
    # the 6 mm lower shank; the wider ones hold both, their centroid on the shank, the ring above
    # it a jaw obstacle): with the option on that region is refused for the hollow
    only4 = dict(split_region_depths_m=(0.004,))
    a = GripperPoseEstimator(cell, gripper, VisionParams(**only4)).compute([depth])
    assert a.hypotheses[0].valid and np.hypot(a.pose.x_m - ring.x_m, a.pose.y_m - ring.y_m) < 0.003
    b = GripperPoseEstimator(cell, gripper, VisionParams(max_hollow_between_jaws_m=0.010, **only4)).compute([depth])
    assert b.hypotheses[0].reason.startswith(HOLLOW_REASON)
