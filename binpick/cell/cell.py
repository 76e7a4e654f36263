"""The work cell as the services are told about it: nominal poses and parameters from config/cell.json.

World W: z up, floor at z = 0, metres. Poses in the JSON file are ``{"p_m": [...], "rpy_deg": [r, p, y]}``
with R = Rz(yaw) Ry(pitch) Rx(roll). The emulator's truth differs from these nominal values by a
seeded calibration-sized error; services only ever read this file.

Frames: B robot base, F flange, S JR3 sensor frame, G gripper/TCP frame (z_G approach, x_G jaw
closing direction), I ADIS16364 IMU frame, C Kinect optical frame (x right, y down, z forward),
F_feed the seated pose of the part's frame O on the feeder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.cell.gripper import GripperGeometry, load_gripper
from binpick.dynamics.load_model import phi_from_body
from binpick.geometry.camera import PinholeCamera

CONFIG_PATH = Path(__file__).resolve().parents[2] / "config" / "cell.json"


def rpy_to_R(rpy_rad: np.ndarray) -> np.ndarray:
    """Rotation from fixed-axis roll, pitch, yaw (rad): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(a) for a in rpy_rad)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def pose_from_json(d: dict) -> np.ndarray:
    """4x4 pose from ``{"p_m": [x, y, z], "rpy_deg": [r, p, y]}``."""
    X = np.eye(4)
    X[:3, :3] = rpy_to_R(np.deg2rad(d.get("rpy_deg", [0.0, 0.0, 0.0])))
    X[:3, 3] = np.asarray(d["p_m"], dtype=float)
    return X


def _box_inertia(mass_kg: float, size_m: np.ndarray) -> np.ndarray:
    a, b, c = (float(s) for s in size_m)
    return mass_kg / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _cylinder_z_inertia(mass_kg: float, radius_m: float, height_m: float) -> np.ndarray:
    i_perp = mass_kg * (3.0 * radius_m**2 + height_m**2) / 12.0
    return np.diag([i_perp, i_perp, 0.5 * mass_kg * radius_m**2])


@dataclass(frozen=True)
class OpenBox:
    """An open-topped box (bin): centre of the floor's top face in W, inner size, walls (m)."""

    floor_centre_W: np.ndarray
    inner_size_m: np.ndarray
    wall_height_m: float
    wall_thickness_m: float
    floor_thickness_m: float = 0.0

    def contains_xy(self, p_W: np.ndarray, margin_m: float = 0.0) -> bool:
        """True when p_W's (x, y) lies inside the inner walls shrunk by margin_m."""
        d = np.abs(np.asarray(p_W, dtype=float)[:2] - self.floor_centre_W[:2])
        return bool(np.all(d <= 0.5 * self.inner_size_m - margin_m))


@dataclass(frozen=True)
class Marker:
    """Calibration marker rho_i: the centre of the top face of a round post, in W (m)."""

    name: str
    p_W: np.ndarray
    radius_m: float


@dataclass(frozen=True)
class Feeder:
    """Feeder fixture: X_WF is the pose of the part frame O when the part is seated on the pins."""

    part: str
    X_WF: np.ndarray
    base_size_m: np.ndarray
    base_centre_F: np.ndarray
    pins: tuple[tuple[np.ndarray, float], ...]  # (centre in F, radius m)
    pin_height_m: float


@dataclass(frozen=True)
class GripperBody:
    """Mass model of the wrist load: tool side of the JR3, ADIS16364, gripper housing and two jaws.

    Every solid is uniform; positions follow the frames of :class:`CellDescription`.
    """

    geometry: GripperGeometry
    jr3_diameter_m: float
    jr3_height_m: float
    jr3_mass_robot_side_kg: float
    jr3_mass_tool_side_kg: float
    imu_size_m: np.ndarray
    imu_mass_kg: float
    housing_size_m: np.ndarray
    housing_mass_kg: float
    jaw_mass_kg: float
    grip_force_n: float
    valve_delay_s: float
    pressure_time_constant_s: float
    jaw_damping_nspm: float

    @property
    def jaw_size_m(self) -> np.ndarray:
        """Jaw box extents along x_G (thickness), y_G (width), z_G (finger length), m."""
        g = self.geometry
        return np.array([g.jaw_thickness_m, g.jaw_width_m, g.finger_length_m])


@dataclass(frozen=True)
class CellDescription:
    """Nominal description of the work cell (see module docstring for frames and units)."""

    name: str
    X_WB: np.ndarray
    bin: OpenBox
    camera: PinholeCamera
    X_WC: np.ndarray
    camera_znear_m: float
    camera_zfar_m: float
    markers: tuple[Marker, ...]
    feeder: Feeder
    dropoff: OpenBox
    X_FS: np.ndarray
    X_SG: np.ndarray
    X_SI: np.ndarray
    gripper: GripperBody

    # --- gripper inertial parameters (paper Eq. 4 needs them in S) -------------------------------
    def phi_gripper_fixed_S(self) -> np.ndarray:
        """phi in S of the rigid part of the wrist load: JR3 tool side, IMU and gripper housing."""
        g = self.gripper
        h_half = 0.5 * g.jr3_height_m
        phi = phi_from_body(
            g.jr3_mass_tool_side_kg,
            np.array([0.0, 0.0, -0.5 * h_half]),
            _cylinder_z_inertia(g.jr3_mass_tool_side_kg, 0.5 * g.jr3_diameter_m, h_half),
        )
        phi = phi + phi_from_body(
            g.housing_mass_kg,
            np.array([0.0, 0.0, 0.5 * g.housing_size_m[2]]),
            _box_inertia(g.housing_mass_kg, g.housing_size_m),
        )
        phi = phi + phi_from_body(
            g.imu_mass_kg, self.X_SI[:3, 3], _box_inertia(g.imu_mass_kg, g.imu_size_m), self.X_SI[:3, :3]
        )
        return phi

    def p_SJ(self, gap_m: float) -> np.ndarray:
        """(2, 3) centres of the two jaw boxes in S at inner gap gap_m (jaw 0 on +x_G)."""
        t, _, L = self.gripper.jaw_size_m
        x = 0.5 * gap_m + 0.5 * t
        p_G = np.array([[x, 0.0, -0.5 * L], [-x, 0.0, -0.5 * L]])
        return p_G @ self.X_SG[:3, :3].T + self.X_SG[:3, 3]

    def phi_gripper_S(self, gap_m: float) -> np.ndarray:
        """phi in S of the whole wrist load without a part, with the jaws at inner gap gap_m (m)."""
        g = self.gripper
        I_jaw = _box_inertia(g.jaw_mass_kg, g.jaw_size_m)
        phi = self.phi_gripper_fixed_S()
        for p in self.p_SJ(gap_m):
            phi = phi + phi_from_body(g.jaw_mass_kg, p, I_jaw, self.X_SG[:3, :3])
        return phi

    @classmethod
    def from_dict(cls, d: dict) -> "CellDescription":
        cam = d["camera"]
        camera = PinholeCamera.from_fov(int(cam["width"]), int(cam["height"]), cam["hfov_deg"], cam["vfov_deg"])

        def open_box(b: dict) -> OpenBox:
            return OpenBox(
                np.asarray(b["floor_centre_W_m"], dtype=float),
                np.asarray(b["inner_size_m"], dtype=float),
                float(b["wall_height_m"]),
                float(b["wall_thickness_m"]),
                float(b.get("floor_thickness_m", 0.0)),
            )

        fd = d["feeder"]
        feeder = Feeder(
            part=fd["part"],
            X_WF=pose_from_json(fd["X_WF"]),
            base_size_m=np.asarray(fd["base_size_m"], dtype=float),
            base_centre_F=np.asarray(fd["base_centre_F_m"], dtype=float),
            pins=tuple((np.asarray(p["centre_F_m"], dtype=float), float(p["radius_m"])) for p in fd["pins"]),
            pin_height_m=float(fd["pin_height_m"]),
        )
        w, gd = d["wrist"], d["gripper"]
        gripper = GripperBody(
            geometry=load_gripper(gd["geometry"]),
            jr3_diameter_m=float(w["jr3"]["diameter_m"]),
            jr3_height_m=float(w["jr3"]["height_m"]),
            jr3_mass_robot_side_kg=float(w["jr3"]["mass_robot_side_kg"]),
            jr3_mass_tool_side_kg=float(w["jr3"]["mass_tool_side_kg"]),
            imu_size_m=np.asarray(w["imu"]["size_m"], dtype=float),
            imu_mass_kg=float(w["imu"]["mass_kg"]),
            housing_size_m=np.asarray(gd["housing_size_m"], dtype=float),
            housing_mass_kg=float(gd["housing_mass_kg"]),
            jaw_mass_kg=float(gd["jaw_mass_kg"]),
            grip_force_n=float(gd["grip_force_n"]),
            valve_delay_s=float(gd["valve_delay_s"]),
            pressure_time_constant_s=float(gd["pressure_time_constant_s"]),
            jaw_damping_nspm=float(gd["jaw_damping_nspm"]),
        )
        return cls(
            name=d["name"],
            X_WB=pose_from_json(d["robot"]["X_WB"]),
            bin=open_box(d["bin"]),
            camera=camera,
            X_WC=pose_from_json(cam["X_WC"]),
            camera_znear_m=float(cam.get("znear_m", 0.3)),
            camera_zfar_m=float(cam.get("zfar_m", 4.0)),
            markers=tuple(
                Marker(m["name"], np.asarray(m["p_W_m"], dtype=float), float(m["radius_m"])) for m in d["markers"]
            ),
            feeder=feeder,
            dropoff=open_box(d["dropoff"]),
            X_FS=pose_from_json(w["X_FS"]),
            X_SG=pose_from_json(w["X_SG"]),
            X_SI=pose_from_json(w["X_SI"]),
            gripper=gripper,
        )


def load_cell(path: str | Path = CONFIG_PATH) -> CellDescription:
    """Load the nominal cell description (default: config/cell.json)."""
    with open(path, encoding="utf-8") as f:
        return CellDescription.from_dict(json.load(f))
