"""The emulator's truth: the nominal cell perturbed by a seeded, calibration-sized error.

Services read the nominal ``config/cell.json`` and the nominal arm (``binpick.robot.parameters``);
the emulator simulates :class:`TrueCell`: its own copy of the arm (joint positions, joint zeros,
link masses and centres of mass), the robot base, the tool frame, the camera's pose and intrinsics,
the Kinect's depth scale, the bin, feeder and drop-off poses, the gripper housing, the IMU mounting,
the joint stiffness, and the sensors' noise levels. The sizes are those a real calibration leaves
(see :class:`sim.config.CalibrationError`); ``rng`` None gives an ideal cell (truth = nominal).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from binpick.cell.cell import CellDescription, Feeder, OpenBox
from binpick.dynamics.load_model import inertia_about_com, phi_from_body
from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import rot_vec
from binpick.robot.parameters import RX60, ArmParameters
from sim.config import AdisNoise, CalibrationError, JawSensorConfig, Jr3Noise
from sim.sensors.kinect import KinectNoiseParams


@dataclass(frozen=True)
class TrueArm:
    """The emulated arm where it differs from the nominal one the controller models.

    joint_offsets_m: (6, 3) the position of joint i's point relative to joint i-1's (to B for
        joint 1), in link frame L(i-1) at q = 0 (nominal: ``ArmParameters.joint_offsets_m``).
    joint_zero_rad: (6,) link angle minus the encoder's reading (the encoders' zero error).
    link_phi: (7, 10) inertial parameters of the base and links 1..6 in their link frames.
    """

    joint_offsets_m: np.ndarray
    joint_zero_rad: np.ndarray
    link_phi: np.ndarray

    @classmethod
    def nominal(cls, arm: ArmParameters) -> "TrueArm":
        return cls(np.array(arm.joint_offsets_m, dtype=float), np.zeros(6), np.array([l.phi for l in arm.links]))


@dataclass(frozen=True)
class TrueCell:
    """What the emulator simulates where it differs from the nominal cell.

    ``cell`` is the nominal description with the true geometry put in (X_WB, X_SG, X_WC, X_SI,
    the camera intrinsics, bin, feeder and drop-off); the other fields are what the cell file does
    not describe. ``jr3``, ``adis``, ``kinect`` and ``jaw_sensor`` are the sensor models as emulated
    (noise levels perturbed, the JR3's warm-up drift, the Kinect's depth scale and artefacts)."""

    X_WC: np.ndarray  # true camera optical frame in W
    X_SI: np.ndarray  # true IMU mounting in S
    housing_mass_kg: float
    housing_com_S: np.ndarray  # true centre of mass of the gripper housing in S
    housing_inertia_scale: np.ndarray  # (3,) factors on the housing's principal moments
    joint_stiffness_scale: np.ndarray  # (6,) factors on the arm's nominal joint stiffness
    cell: CellDescription | None = None
    arm: TrueArm | None = None
    jr3: Jr3Noise = Jr3Noise()
    adis: AdisNoise = AdisNoise()
    kinect: KinectNoiseParams = KinectNoiseParams()
    jaw_sensor: JawSensorConfig = JawSensorConfig()

    @property
    def camera(self) -> PinholeCamera:
        return self.cell.camera

    @property
    def X_WB(self) -> np.ndarray:
        return self.cell.X_WB

    @property
    def X_SG(self) -> np.ndarray:
        return self.cell.X_SG


def _bounded(rng: np.random.Generator, lo_hi: tuple[float, float], shape: int | None = None) -> np.ndarray | float:
    """A magnitude uniform in [lo, hi] with a random sign (shape None) or direction (a 3-vector)."""
    lo, hi = lo_hi
    if shape is None:
        return float(rng.uniform(lo, hi) * rng.choice([-1.0, 1.0]))
    u = rng.normal(size=shape)
    return rng.uniform(lo, hi) * u / np.linalg.norm(u)


def _link_extent_m(arm: ArmParameters, i: int) -> float:
    """How far link i's solids reach from its joint, m (the scale of its centre-of-mass error)."""
    prims = arm.links[i].primitives
    return max(max(np.linalg.norm(p.p_from_m), np.linalg.norm(p.p_to_m)) + p.radius_m for p in prims)


def _perturb_arm(arm: ArmParameters, err: CalibrationError, rng: np.random.Generator) -> TrueArm:
    offsets = np.array(arm.joint_offsets_m, dtype=float)
    for i in range(6):
        offsets[i] += _bounded(rng, err.link_offset_m, 3)
    zero = np.deg2rad([_bounded(rng, err.joint_zero_deg) for _ in range(6)])
    phis = []
    for i, link in enumerate(arm.links):
        m = link.mass_kg * (1.0 + _bounded(rng, err.link_mass_rel))
        c = link.p_LC_m + _bounded(rng, err.link_com_rel, 3) * _link_extent_m(arm, i)
        # the same shape about the centre of mass, scaled with the mass
        phis.append(phi_from_body(m, c, inertia_about_com(link.phi) * (m / link.mass_kg)))
    return TrueArm(offsets, zero, np.array(phis))


def _move_box(box: OpenBox, d_W: np.ndarray) -> OpenBox:
    return replace(box, floor_centre_W=box.floor_centre_W + d_W)


def _scaled(noise, factors: dict[str, float]):
    return replace(noise, **{k: getattr(noise, k) * f for k, f in factors.items()})


def _noise_levels(rng: np.random.Generator, rel: float, jr3: Jr3Noise, adis: AdisNoise, kinect: KinectNoiseParams,
                  jaw: JawSensorConfig) -> tuple[Jr3Noise, AdisNoise, KinectNoiseParams, JawSensorConfig]:
    """White-noise levels within +-rel of the datasheet values the services use."""
    def draw(names):
        return {n: float(1.0 + rng.uniform(-rel, rel)) for n in names}
    jr3 = _scaled(jr3, draw(("force_sigma_n", "torque_sigma_nm", "accel_sigma_mps2", "angaccel_sigma_radps2",
                             "force_drift_n_per_sqrt_s", "torque_drift_nm_per_sqrt_s")))
    adis = _scaled(adis, draw(("gyro_sigma_radps", "accel_sigma_mps2")))
    kinect = _scaled(kinect, draw(("axial_sigma_ref_m",)))
    jaw = _scaled(jaw, draw(("noise_sigma_m",)))
    return jr3, adis, kinect, jaw


def ideal_sensors(jr3: Jr3Noise, kinect: KinectNoiseParams, jaw: JawSensorConfig) -> tuple[Jr3Noise, KinectNoiseParams, JawSensorConfig]:
    """The sensor models of an ideal cell: no JR3 warm-up drift, the Kinect without correlated noise,
    flying pixels or depth-scale error, the exact jaw gap."""
    return (replace(jr3, force_thermal_drift_n=0.0, torque_thermal_drift_nm=0.0),
            replace(kinect, depth_scale=1.0, correlated_share=0.0, flying_pixel_prob=0.0),
            JawSensorConfig(0.0, 0.0))


def perturb_cell(cell: CellDescription, err: CalibrationError, rng: np.random.Generator | None,
                 arm: ArmParameters = RX60, jr3: Jr3Noise = Jr3Noise(), adis: AdisNoise = AdisNoise(),
                 kinect: KinectNoiseParams = KinectNoiseParams(), jaw: JawSensorConfig = JawSensorConfig()) -> TrueCell:
    """Draw the truth from the nominal cell; rng None gives the nominal values exactly (an ideal cell)."""
    g = cell.gripper
    housing_com = np.array([0.0, 0.0, 0.5 * g.housing_size_m[2]])
    if rng is None:
        jr3, kinect, jaw = ideal_sensors(jr3, kinect, jaw)
        return TrueCell(cell.X_WC.copy(), cell.X_SI.copy(), g.housing_mass_kg, housing_com, np.ones(3), np.ones(6),
                        cell, TrueArm.nominal(arm), jr3, adis, kinect, jaw)
    X_WC = cell.X_WC.copy()
    X_WC[:3, 3] += rng.normal(0.0, err.camera_position_m, 3)
    X_WC[:3, :3] = rot_vec(rng.normal(0.0, np.deg2rad(err.camera_rotation_deg), 3)) @ X_WC[:3, :3]
    X_SI = cell.X_SI.copy()
    X_SI[:3, :3] = X_SI[:3, :3] @ rot_vec(rng.normal(0.0, np.deg2rad(err.imu_rotation_deg), 3))
    mass = g.housing_mass_kg * (1.0 + rng.normal(0.0, err.gripper_mass_rel))
    com = housing_com + rng.normal(0.0, err.gripper_com_m, 3)
    scale = 1.0 + rng.normal(0.0, err.gripper_inertia_rel, 3)
    # drawn last, so the draws above are those of a seed before the stiffness error existed
    k_scale = 1.0 + rng.normal(0.0, err.joint_stiffness_rel, 6)
    # what a calibrated cell still gets wrong (drawn after the above, which keep their values)
    true_arm = _perturb_arm(arm, err, rng)
    X_WB = cell.X_WB.copy()
    X_WB[:3, 3] += _bounded(rng, err.base_position_m, 3)
    X_WB[:3, :3] = rot_vec(np.deg2rad(_bounded(rng, err.base_rotation_deg, 3))) @ X_WB[:3, :3]
    X_SG = cell.X_SG.copy()
    X_SG[:3, 3] += _bounded(rng, err.tool_position_m, 3)
    cam = cell.camera
    camera = PinholeCamera(cam.width, cam.height,
                           cam.fx * (1.0 + rng.uniform(-err.focal_rel, err.focal_rel)),
                           cam.fy * (1.0 + rng.uniform(-err.focal_rel, err.focal_rel)),
                           cam.cx + rng.uniform(-err.principal_point_px, err.principal_point_px),
                           cam.cy + rng.uniform(-err.principal_point_px, err.principal_point_px))
    bin_ = _move_box(cell.bin, _bounded(rng, err.fixture_position_m, 3))
    dropoff = _move_box(cell.dropoff, _bounded(rng, err.fixture_position_m, 3))
    X_WF = cell.feeder.X_WF.copy()
    X_WF[:3, 3] += _bounded(rng, err.fixture_position_m, 3)
    feeder: Feeder = replace(cell.feeder, X_WF=X_WF)
    kinect = replace(kinect, depth_scale=kinect.depth_scale * (1.0 + rng.uniform(-err.depth_scale_rel, err.depth_scale_rel)))
    jr3, adis, kinect, jaw = _noise_levels(rng, err.noise_level_rel, jr3, adis, kinect, jaw)
    true = replace(cell, X_WB=X_WB, X_SG=X_SG, X_WC=X_WC, X_SI=X_SI, camera=camera, bin=bin_, dropoff=dropoff, feeder=feeder)
    return TrueCell(X_WC, X_SI, float(mass), com, np.clip(scale, 0.5, 1.5), np.clip(k_scale, 0.5, 1.5),
                    true, true_arm, jr3, adis, kinect, jaw)
