"""Configuration of the emulator: physics, servo and structure, sensor noise, calibration error.

Every number that shapes what the emulator produces lives here, so an experiment can freeze it
(``EmulatorConfig.to_dict`` is JSON-ready and hashable).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

from sim.sensors.kinect import KinectNoiseParams


@dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo settings and the arm's drive/structure model.

    The control cycle is ``cycle_s``; physics runs ``substeps`` steps of ``cycle_s / substeps`` inside it.
    Flexible joints: each joint is a motor-side hinge (servo, encoder, reflected rotor inertia) in
    series with a link-side hinge of finite stiffness and damping. The stiffness is the arm's
    nominal ``joint_stiffness_nm_per_rad`` (binpick.robot.parameters, what the controller knows)
    times the truth's calibration error (``CalibrationError.joint_stiffness_rel``); the damping gives
    the locked-rotor mode of each joint the ratio ``joint_damping_ratio`` at q_home.
    """

    cycle_s: float = 0.002
    substeps: int = 2
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 10.0
    solver_iterations: int = 50
    noslip_iterations: int = 10  # applied only in cycles that start with a part touching the jaws
    sleep: bool = True  # resting parts sleep (MuJoCo islands) until something touches them
    sleep_tolerance: float = 0.01
    flexible_joints: bool = True
    joint_damping_ratio: float = 0.04
    rotor_inertia_kgm2: tuple[float, ...] = (1.2, 1.2, 0.6, 0.06, 0.06, 0.03)
    servo_bandwidth_hz: tuple[float, ...] = (12.0, 12.0, 12.0, 15.0, 15.0, 15.0)
    servo_damping_ratio: float = 1.0
    gravity_feedforward: bool = True
    jaw_friction: tuple[float, float, float] = (0.9, 0.001, 0.0001)
    # Jaw contacts stiffer than MuJoCo's default: light jaws pushed by 120 N sink into soft contacts.
    jaw_solref: tuple[float, float] = (0.002, 1.0)
    jaw_solimp: tuple[float, float, float] = (0.95, 0.99, 0.0005)
    jaw_armature_kg: float = 0.1  # piston and wedge mechanism reflected onto each jaw
    part_friction: tuple[float, float, float] = (0.5, 0.001, 0.0001)
    world_friction: tuple[float, float, float] = (0.5, 0.001, 0.0001)

    @property
    def timestep_s(self) -> float:
        return self.cycle_s / self.substeps


@dataclass(frozen=True)
class Jr3Noise:
    """JR3 85M35A3 noise: white sigma per 2 ms sample, bias sigma per run, drift random walk per sqrt(s)."""

    force_sigma_n: float = 0.04
    torque_sigma_nm: float = 0.002
    force_bias_sigma_n: float = 0.5
    torque_bias_sigma_nm: float = 0.02
    force_drift_n_per_sqrt_s: float = 0.01
    torque_drift_nm_per_sqrt_s: float = 0.0005
    accel_sigma_mps2: float = 0.05
    accel_bias_sigma_mps2: float = 0.05
    angaccel_sigma_radps2: float = 1.0
    angaccel_bias_sigma_radps2: float = 0.2
    # Warm-up (temperature) drift of the offsets: each channel moves by up to this much, settling
    # with thermal_tau_s after power-up (the strain gauges and electronics warming in the wrist).
    force_thermal_drift_n: float = 0.3
    torque_thermal_drift_nm: float = 0.01
    thermal_tau_s: float = 900.0


@dataclass(frozen=True)
class AdisNoise:
    """ADIS16364: gyro 0.044 deg/s/sqrt(Hz) and accel 0.27 mg/sqrt(Hz) densities at 250 Hz bandwidth."""

    gyro_sigma_radps: float = 0.0122  # 0.7 deg/s rms
    gyro_bias_sigma_radps: float = 0.0017  # 0.1 deg/s
    accel_sigma_mps2: float = 0.042  # 4.3 mg rms
    accel_bias_sigma_mps2: float = 0.01


@dataclass(frozen=True)
class EncoderConfig:
    counts_per_rev: int = 2**20


@dataclass(frozen=True)
class JawSensorConfig:
    """The gripper's jaw-position sensor (an analogue stroke sensor on the piston): white noise and
    the resolution it reads the inner gap to (0 for both: the exact gap)."""

    noise_sigma_m: float = 2e-5
    resolution_m: float = 5e-5


@dataclass(frozen=True)
class CalibrationError:
    """Differences between the nominal cell file and the emulator's truth.

    The first group are one-sigma normal draws. The rest are what a real cell leaves after its
    calibration, drawn bounded: a (lo, hi) pair is a magnitude uniform in [lo, hi] with a random sign
    (scalars) or direction (vectors); a single value is a uniform draw in [-value, value] (relative
    for ``*_rel``). ``sim.calibration.perturb_cell`` draws them; the services only read the nominal.
    """

    camera_position_m: float = 0.002
    camera_rotation_deg: float = 0.15
    gripper_mass_rel: float = 0.01
    gripper_com_m: float = 0.001
    gripper_inertia_rel: float = 0.03
    imu_rotation_deg: float = 0.3
    joint_stiffness_rel: float = 0.05  # of each joint's nominal stiffness
    link_offset_m: tuple[float, float] = (1e-4, 5e-4)  # each joint's position relative to the one before
    joint_zero_deg: tuple[float, float] = (0.01, 0.05)  # link angle minus the encoder's
    link_mass_rel: tuple[float, float] = (0.03, 0.05)
    link_com_rel: tuple[float, float] = (0.03, 0.05)  # of the link's extent from its joint
    tool_position_m: tuple[float, float] = (2.5e-4, 5e-4)  # the TCP G in S (X_SG)
    base_position_m: tuple[float, float] = (5e-4, 1e-3)  # X_WB
    base_rotation_deg: tuple[float, float] = (0.025, 0.05)
    focal_rel: float = 0.005  # fx, fy
    principal_point_px: float = 2.0  # cx, cy
    depth_scale_rel: float = 0.005  # the Kinect's depth scale
    fixture_position_m: tuple[float, float] = (5e-4, 1e-3)  # bin, feeder and drop-off
    noise_level_rel: float = 0.3  # white-noise levels of every sensor against the datasheet values


@dataclass(frozen=True)
class DriveLimits:
    """When a setpoint is refused: beyond these multiples of the arm's velocity/acceleration limits.

    ``max_command_age_steps``: a command answering a step at most this many steps back is still
    applied (counted as late) if nothing newer came; older ones are held. 0 (lockstep): only a command
    answering the current step counts. Real time allows a few steps of latency, as a drive interface
    with a setpoint timeout does, so a controller that answers one cycle late still moves the arm;
    such a command is placed on sim time (moved on by its age along its own velocity and
    acceleration), and for up to ``extrapolate_missing_steps`` cycles without any new command the
    drive goes on along the last one before it holds. Both 0 in lockstep: a missing command holds."""

    velocity_margin: float = 1.10
    acceleration_margin: float = 2.0
    max_command_age_steps: int = 0
    extrapolate_missing_steps: int = 0


@dataclass(frozen=True)
class EmulatorConfig:
    seed: int = 0
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    jr3: Jr3Noise = field(default_factory=Jr3Noise)
    adis: AdisNoise = field(default_factory=AdisNoise)
    encoders: EncoderConfig = field(default_factory=EncoderConfig)
    jaw_sensor: JawSensorConfig = field(default_factory=JawSensorConfig)
    kinect: KinectNoiseParams = field(default_factory=KinectNoiseParams)
    calibration: CalibrationError = field(default_factory=CalibrationError)
    drive: DriveLimits = field(default_factory=DriveLimits)
    depth: bool = True
    depth_rate_hz: int = 30
    # The one switch for an ideal cell (tests that need it): the truth is the nominal cell exactly,
    # every sensor at its datasheet noise level, no JR3 warm-up drift, the exact jaw gap, and the
    # Kinect without correlated noise, flying pixels or depth-scale error. The sensors' per-run
    # biases, the JR3's random-walk drift, the Kinect's disparity quantisation, shadows and drift stay.
    perfect_calibration: bool = False

    @property
    def perturbed(self) -> bool:
        """Whether the emulator differs from what the services are told (recorded in summaries)."""
        return not self.perfect_calibration

    def to_dict(self) -> dict:
        return asdict(self)

    def config_hash(self) -> str:
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]
