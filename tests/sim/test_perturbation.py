"""The emulator differs from what the services are told: every calibrated quantity by a seeded,
bounded amount (read back from the MuJoCo model the emulator steps), the sensors' extra artefacts
are there, one switch (``perfect_calibration``) turns all of it off, and the services' code never
imports the emulator or names a truth key."""

import ast
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.geometry.camera import PinholeCamera
from binpick.robot.parameters import RX60
from sim.calibration import perturb_cell
from sim.config import AdisNoise, CalibrationError, EmulatorConfig, JawSensorConfig, Jr3Noise
from sim.emulator import CellEmulator
from sim.sensors.encoders import JawSensor
from sim.sensors.jr3 import Jr3Model
from sim.sensors.kinect import KinectDepthModel, KinectNoiseParams

CELL = load_cell()
ERR = CalibrationError()
REPO = Path(__file__).resolve().parents[2]
SEEDS = range(12)


def _within(x, lo_hi, rtol=1e-9):
    lo, hi = lo_hi
    return np.all(np.asarray(x) >= lo * (1 - rtol)) and np.all(np.asarray(x) <= hi * (1 + rtol))


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))))


def _truths():
    return [perturb_cell(CELL, ERR, np.random.default_rng([s, 1])) for s in SEEDS]


def _body(m, name):
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)


def _geom_pos(m, name):
    return m.geom_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)]


@pytest.fixture(scope="module")
def emulators():
    """(perturbed, ideal) emulators of one seed."""
    cfg = EmulatorConfig(depth=False, seed=4)
    pert, ideal = CellEmulator(cfg, depth="off"), CellEmulator(replace(cfg, perfect_calibration=True), depth="off")
    yield pert, ideal
    pert.close()
    ideal.close()


def test_arm_kinematics_and_masses_are_a_perturbed_copy_in_the_model(emulators):
    pert, ideal = emulators
    m, m0 = pert.model, ideal.model
    nominal_rel = np.array(RX60.joint_offsets_m)
    nominal_zero_quat = np.array([1.0, 0.0, 0.0, 0.0])
    for i in range(6):
        rotor = _body(m, f"rotor{i + 1}")  # the joint's motor side sits at the joint's position
        d = np.linalg.norm(m.body_pos[rotor] - nominal_rel[i])
        assert _within(d, ERR.link_offset_m), (i, d)
        np.testing.assert_allclose(m0.body_pos[_body(m0, f"rotor{i + 1}")], nominal_rel[i], atol=1e-12)
        link = _body(m, f"link{i + 1}")
        zero_deg = 2.0 * np.degrees(np.arccos(min(1.0, abs(m.body_quat[link][0]))))
        assert _within(zero_deg, ERR.joint_zero_deg, rtol=1e-6), (i, zero_deg)
        np.testing.assert_allclose(m0.body_quat[_body(m0, f"link{i + 1}")], nominal_zero_quat, atol=1e-12)
        nominal = RX60.links[i + 1]
        extra = m0.body_mass[_body(m0, f"link{i + 1}")] - nominal.mass_kg  # the JR3's robot side on link 6
        rel = abs((m.body_mass[link] - extra) / nominal.mass_kg - 1.0)
        assert _within(rel, ERR.link_mass_rel), (i, rel)


def test_centres_of_mass_move_by_a_few_percent_of_the_link():
    for t in _truths():
        for i in range(1, 7):
            link = RX60.links[i]
            extent = max(max(np.linalg.norm(p.p_from_m), np.linalg.norm(p.p_to_m)) + p.radius_m for p in link.primitives)
            c = t.arm.link_phi[i][1:4] / t.arm.link_phi[i][0]
            assert _within(np.linalg.norm(c - link.p_LC_m) / extent, ERR.link_com_rel)


def test_base_tool_camera_and_fixtures_differ_by_bounded_seeded_amounts(emulators):
    pert, ideal = emulators
    m, m0 = pert.model, ideal.model
    tc = pert.truth_cell
    # the model the emulator steps is built from the truth
    np.testing.assert_allclose(m.body_pos[_body(m, "link0")], tc.X_WB[:3, 3], atol=1e-12)
    np.testing.assert_allclose(m0.body_pos[_body(m0, "link0")], CELL.X_WB[:3, 3], atol=1e-12)
    site_G = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp_G")
    np.testing.assert_allclose(m.site_pos[site_G], tc.X_SG[:3, 3], atol=1e-12)
    np.testing.assert_allclose(_geom_pos(m, "bin_floor")[:2], tc.cell.bin.floor_centre_W[:2], atol=1e-12)
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "kinect")
    fx_model = m.cam_intrinsic[cam][0] / m.cam_sensorsize[cam][0] * m.cam_resolution[cam][0]
    assert abs(fx_model - tc.camera.fx) < 1e-3 and abs(fx_model - CELL.camera.fx) > 1e-3
    for t in _truths():
        assert _within(np.linalg.norm(t.X_WB[:3, 3] - CELL.X_WB[:3, 3]), ERR.base_position_m)
        assert _within(_angle_deg(t.X_WB[:3, :3] @ CELL.X_WB[:3, :3].T), ERR.base_rotation_deg, rtol=1e-6)
        assert _within(np.linalg.norm(t.X_SG[:3, 3] - CELL.X_SG[:3, 3]), ERR.tool_position_m)
        for true, nominal in ((t.cell.bin.floor_centre_W, CELL.bin.floor_centre_W),
                              (t.cell.dropoff.floor_centre_W, CELL.dropoff.floor_centre_W),
                              (t.cell.feeder.X_WF[:3, 3], CELL.feeder.X_WF[:3, 3])):
            assert _within(np.linalg.norm(true - nominal), ERR.fixture_position_m)
        c, c0 = t.camera, CELL.camera
        assert max(abs(c.fx / c0.fx - 1), abs(c.fy / c0.fy - 1)) <= ERR.focal_rel
        assert max(abs(c.cx - c0.cx), abs(c.cy - c0.cy)) <= ERR.principal_point_px
        assert abs(t.kinect.depth_scale - 1.0) <= ERR.depth_scale_rel
        assert 0.0 < np.linalg.norm(t.X_WC[:3, 3] - CELL.X_WC[:3, 3]) < 5 * ERR.camera_position_m * 3**0.5
    # seeded: the same seed gives the same truth, others another
    a, b = perturb_cell(CELL, ERR, np.random.default_rng([3, 1])), perturb_cell(CELL, ERR, np.random.default_rng([3, 1]))
    np.testing.assert_array_equal(a.arm.joint_offsets_m, b.arm.joint_offsets_m)
    assert a.camera == b.camera and a.kinect == b.kinect
    fxs = {t.camera.fx for t in _truths()}
    assert len(fxs) == len(SEEDS)
    spread = np.array([t.camera.cx - CELL.camera.cx for t in _truths()])
    assert spread.std() > 0.5  # spread over the range, not stuck at one end


def test_noise_levels_within_thirty_percent_of_the_datasheet():
    for t in _truths():
        for ours, sheet, names in ((t.jr3, Jr3Noise(), ("force_sigma_n", "torque_sigma_nm", "accel_sigma_mps2")),
                                   (t.adis, AdisNoise(), ("gyro_sigma_radps", "accel_sigma_mps2")),
                                   (t.kinect, KinectNoiseParams(), ("axial_sigma_ref_m",)),
                                   (t.jaw_sensor, JawSensorConfig(), ("noise_sigma_m",))):
            f = np.array([getattr(ours, n) / getattr(sheet, n) for n in names])
            assert np.all(np.abs(f - 1.0) <= ERR.noise_level_rel) and np.all(f != 1.0)


def test_the_switch_gives_the_nominal_cell_and_ideal_sensors(emulators):
    _, ideal = emulators
    t = ideal.truth_cell
    assert t.camera == CELL.camera
    np.testing.assert_array_equal(t.cell.bin.floor_centre_W, CELL.bin.floor_centre_W)
    np.testing.assert_array_equal(t.X_WB, CELL.X_WB)
    np.testing.assert_array_equal(t.arm.joint_zero_rad, np.zeros(6))
    assert t.kinect.depth_scale == 1.0 and t.kinect.correlated_share == 0.0 and t.kinect.flying_pixel_prob == 0.0
    assert t.jaw_sensor == JawSensorConfig(0.0, 0.0) and t.jr3.force_thermal_drift_n == 0.0
    assert not ideal.config.perturbed and EmulatorConfig().perturbed
    assert ideal.config.config_hash() != EmulatorConfig(seed=4).config_hash()


def test_a_pose_commanded_on_the_nominal_arm_misses_by_millimetres(emulators):
    """The services' kinematics are the nominal arm's: at the same encoder angles the true TCP
    is a millimetre or two away (base, links, zeros, tool)."""
    pert, ideal = emulators
    d = np.linalg.norm(pert.last_output.truth.X_WG[:3, 3] - ideal.last_output.truth.X_WG[:3, 3])
    assert 3e-4 < d < 4e-3, d


def test_jr3_offset_drifts_with_warm_up():
    noise = Jr3Noise(force_drift_n_per_sqrt_s=0.0, torque_drift_nm_per_sqrt_s=0.0)
    jr3 = Jr3Model(noise, np.random.default_rng(1))
    z6, z3 = np.zeros(6), np.zeros(3)
    first = jr3.sample(z6, z3, z3, 0.002)
    start = jr3.thermal_wrench.copy()
    jr3.sample(z6, z3, z3, 1800.0)  # half an hour later
    later = jr3.thermal_wrench
    assert np.abs(start).max() < 1e-5
    assert 0.05 < np.abs(later[:3]).max() <= noise.force_thermal_drift_n
    assert np.all(np.abs(later[3:]) <= noise.torque_thermal_drift_nm)
    assert np.all(np.abs(later) > np.abs(start))
    assert first.force_n.shape == (3,)
    off = Jr3Model(replace(noise, force_thermal_drift_n=0.0, torque_thermal_drift_nm=0.0), np.random.default_rng(1))
    off.sample(z6, z3, z3, 1800.0)
    np.testing.assert_array_equal(off.thermal_wrench, np.zeros(6))


def test_imu_has_a_seeded_bias(emulators):
    pert, _ = emulators
    assert np.linalg.norm(pert.adis.bias_gyro) > 0 and np.linalg.norm(pert.adis.bias_accel) > 0
    again = CellEmulator(EmulatorConfig(depth=False, seed=4), depth="off")
    np.testing.assert_array_equal(again.adis.bias_gyro, pert.adis.bias_gyro)
    again.close()


def test_jaw_gap_reading_is_noisy_and_quantised():
    cfg = JawSensorConfig()
    sensor = JawSensor(cfg, np.random.default_rng(0))
    gap = 0.0123456
    reads = np.array([sensor.read(gap) for _ in range(2000)])
    np.testing.assert_allclose(reads / cfg.resolution_m, np.rint(reads / cfg.resolution_m), atol=1e-9)
    assert len(np.unique(reads)) >= 2
    assert abs(reads.mean() - gap) < 1e-5 and 0.5 * cfg.noise_sigma_m < reads.std() < 2.5 * cfg.noise_sigma_m
    assert JawSensor(JawSensorConfig(0.0, 0.0), np.random.default_rng(0)).read(gap) == gap


CAM = PinholeCamera.kinect_v1()


def _plane(z_m: float) -> np.ndarray:
    return np.full((CAM.height, CAM.width), z_m, np.float32)


def test_kinect_depth_scale_is_applied():
    base = KinectNoiseParams(drift_offset_max_m=0.0, drift_tilt_max_m=0.0, drift_wobble_m=0.0)
    ref = KinectDepthModel(CAM, 3, base).apply(_plane(1.0), 0)
    scaled = KinectDepthModel(CAM, 3, replace(base, depth_scale=1.004)).apply(_plane(1.0), 0)
    diff = scaled[scaled > 0].astype(float).mean() - ref[ref > 0].astype(float).mean()
    assert 3.5 <= diff <= 4.5  # 0.4% of a metre (the mean over the noise, below the 2.8 mm disparity step)


def _noise_neighbour_correlation(params: KinectNoiseParams) -> float:
    depth = KinectDepthModel(CAM, 5, params).apply(_plane(1.5), 0).astype(float)
    e = depth - np.median(depth)
    a, b = e[100:380, 100:539], e[100:380, 101:540]
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


def test_kinect_noise_is_spatially_correlated():
    base = KinectNoiseParams(drift_offset_max_m=0.0, drift_tilt_max_m=0.0, drift_wobble_m=0.0)
    assert _noise_neighbour_correlation(base) > 0.3
    assert abs(_noise_neighbour_correlation(replace(base, correlated_share=0.0))) < 0.1


def test_kinect_flying_pixels_between_the_two_surfaces_at_an_edge():
    base = KinectNoiseParams(lateral_sigma_px=0.0, edge_dropout_prob=0.0, projector_offset_x_m=0.0)
    z = _plane(1.2)
    z[:, 320:] = 1.0  # a 20 cm step along a column
    between = []
    for params in (base, replace(base, flying_pixel_prob=0.0)):
        out = KinectDepthModel(CAM, 6, params).apply(z, 0).astype(float)
        band = out[:, 318:322]
        between.append(np.mean((band > 1030) & (band < 1170)))
    assert between[0] > 0.02 and between[1] == 0.0


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


# Where a truth key may be named: its definition, its schema, the command-line inspection tools,
# and the access rules that keep it from the services.
TRUTH_ALLOWED = {"binpick/keys.py"}
TRUTH_ALLOWED_DIRS = ("binpick/msgs/", "binpick/cli/", "binpick/security/")
TRUTH_NAMES = ("TRUTH_PARTS", "TRUTH_GRASP", "truth_pb2", "sim/truth", "PartPoses", "GraspTruth")


def test_services_never_import_the_emulator_or_name_a_truth_key():
    files = sorted((REPO / "services").rglob("*.py")) + sorted((REPO / "binpick").rglob("*.py"))
    assert len(files) > 50
    for path in files:
        rel = path.relative_to(REPO).as_posix()
        bad = {m for m in _imports(path) if m.split(".")[0] in ("sim", "experiments", "bench", "tests")}
        assert not bad, f"{rel} imports {bad}"
        if rel in TRUTH_ALLOWED or rel.startswith(TRUTH_ALLOWED_DIRS):
            continue
        text = path.read_text(encoding="utf-8")
        named = [n for n in TRUTH_NAMES if n in text]
        assert not named, f"{rel} names {named}"
    # and the check can fail: the emulator's own code names both
    assert "sim" in {m.split(".")[0] for m in _imports(REPO / "experiments" / "inproc_cell.py")}
