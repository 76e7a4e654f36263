"""Parameters of a 6-DoF arm with a spherical wrist, and the RX60-sized arm of the work cell.

Kinematic structure (ortho-parallel basis with spherical wrist, the "OPW" parameters of Brandstötter,
Angerer and Hofbaur 2014), all lengths in metres:

* base frame B: z up along joint 1, x forward (the arm leans towards +x for q2 > 0), origin on the
  joint-1 axis at the mounting face;
* zero pose q = 0: the arm stands straight up ("candle" pose, as Stäubli's own zero);
* joint axes at q = 0 and joint positions (a point on each axis) in B::

      J1  z  (0,       0, 0)
      J2  y  (a1,      0, c1)
      J3  y  (a1,      b, c1 + c2)
      J4  z  (a1 + a2, b, c1 + c2)
      J5  y  (a1 + a2, b, c1 + c2 + c3)              <- wrist centre
      J6  z  (a1 + a2, b, c1 + c2 + c3 + c4)         <- flange centre

  every joint turns right-handed about its listed (positive) axis;
* link frame L_i is rigidly attached to link i, has its origin at joint i's listed position and is
  parallel to B at q = 0 (so the MJCF body of link i sits at the difference of two listed positions,
  with identity orientation, and its joint axis is the listed axis);
* flange frame F = L6: origin at the flange face centre, z out of the flange (the tool's approach
  direction), x parallel to B's x at q = 0.

Link masses, centres of mass and inertias are estimates from primitive solids (capsules, cylinders)
whose sizes follow the RX60's outline; each link lists its primitives so the emulator can build the
same geoms. They are not Stäubli data.

Joint stiffness: each joint is a motor-side drive (encoder) in series with a torsional spring of
stiffness k_i (N m/rad) to its link, so under a static torque tau the link turns tau/k_i beyond the
motor angle the encoder reads (see :mod:`binpick.robot.deflection`). The RX60's values are nominal
estimates (locked-rotor modes of 9-22 Hz at q_home with the work cell's gripper), not Stäubli data;
the emulator simulates them with a calibration-sized error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from binpick.dynamics.load_model import inertia_about_com, phi_from_body

__all__ = ["Primitive", "LinkParameters", "ArmParameters", "RX60", "RX60_DATASHEET_VELOCITY_DEG_S"]

N_JOINTS = 6
# Joint axis of each joint at q = 0, as an index into (x, y, z) of B.
_AXIS_INDEX = (2, 1, 1, 2, 1, 2)


@dataclass(frozen=True)
class Primitive:
    """A solid of uniform density in a link frame: a capsule or cylinder between two points.

    Attributes:
        kind: "capsule" (cylinder with hemispherical caps beyond both end points, as MuJoCo's
            capsule with fromto) or "cylinder".
        p_from_m, p_to_m: end points of the axis segment in the link frame, metres.
        radius_m: radius in metres.
        mass_kg: mass in kg.
    """

    kind: str
    p_from_m: tuple[float, float, float]
    p_to_m: tuple[float, float, float]
    radius_m: float
    mass_kg: float

    def __post_init__(self) -> None:
        if self.kind not in ("capsule", "cylinder"):
            raise ValueError(f"primitive kind must be 'capsule' or 'cylinder', got {self.kind!r}")
        if not (self.radius_m > 0.0 and self.mass_kg > 0.0):
            raise ValueError("primitive radius and mass must be positive")

    def phi(self) -> np.ndarray:
        """Inertial parameters (10,) of this solid about the link-frame origin, in link axes."""
        p0 = np.asarray(self.p_from_m, dtype=float)
        p1 = np.asarray(self.p_to_m, dtype=float)
        h = float(np.linalg.norm(p1 - p0))
        u = (p1 - p0) / h if h > 0.0 else np.array([0.0, 0.0, 1.0])
        r = self.radius_m
        if self.kind == "cylinder":
            i_axis = 0.5 * r * r
            i_perp = (3.0 * r * r + h * h) / 12.0
            i_axis, i_perp = self.mass_kg * i_axis, self.mass_kg * i_perp
        else:
            # Uniform capsule: cylinder of length h plus a sphere split into two end caps.
            v_cyl = math.pi * r * r * h
            v_sph = 4.0 / 3.0 * math.pi * r**3
            m_cyl = self.mass_kg * v_cyl / (v_cyl + v_sph)
            m_sph = self.mass_kg - m_cyl
            i_axis = m_cyl * r * r / 2.0 + m_sph * 2.0 * r * r / 5.0
            i_perp = m_cyl * (h * h / 12.0 + r * r / 4.0) + m_sph * (
                2.0 * r * r / 5.0 + h * h / 4.0 + 3.0 * h * r / 8.0
            )
        I_C = i_perp * (np.eye(3) - np.outer(u, u)) + i_axis * np.outer(u, u)
        return phi_from_body(self.mass_kg, 0.5 * (p0 + p1), I_C)


@dataclass(frozen=True)
class LinkParameters:
    """One link: its name and the primitive solids it is made of (in its link frame)."""

    name: str
    primitives: tuple[Primitive, ...]

    @cached_property
    def phi(self) -> np.ndarray:
        """Inertial parameters (10,) of the link about its frame origin, in link axes."""
        out = np.sum([p.phi() for p in self.primitives], axis=0)
        out.flags.writeable = False
        return out

    @property
    def mass_kg(self) -> float:
        """Link mass in kg."""
        return float(self.phi[0])

    @property
    def p_LC_m(self) -> np.ndarray:
        """Centre of mass in the link frame, metres."""
        return self.phi[1:4] / self.phi[0]

    @property
    def inertia_about_com_kgm2(self) -> np.ndarray:
        """3x3 inertia about the centre of mass in link axes, kg m^2."""
        return inertia_about_com(self.phi)


@dataclass(frozen=True)
class ArmParameters:
    """Geometry, limits and mass estimates of a 6-DoF arm with a spherical wrist (see module doc).

    Lengths in metres (OPW names), angles in rad, rates in rad/s, rad/s^2, rad/s^3. Tuples have one
    entry per joint, joint 1 first. ``links`` holds the fixed base (index 0) and links 1..6.
    ``joint_stiffness_nm_per_rad`` holds the torsional stiffness between each motor and its link,
    N m/rad; empty for an arm modelled as rigid.
    """

    name: str
    a1_m: float
    a2_m: float
    b_m: float
    c1_m: float
    c2_m: float
    c3_m: float
    c4_m: float
    joint_lower_rad: tuple[float, ...]
    joint_upper_rad: tuple[float, ...]
    velocity_limit_rad_s: tuple[float, ...]
    acceleration_limit_rad_s2: tuple[float, ...]
    jerk_limit_rad_s3: tuple[float, ...]
    q_home_rad: tuple[float, ...]
    links: tuple[LinkParameters, ...] = field(default=(), compare=True, repr=False)
    joint_stiffness_nm_per_rad: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for name in (
            "joint_lower_rad",
            "joint_upper_rad",
            "velocity_limit_rad_s",
            "acceleration_limit_rad_s2",
            "jerk_limit_rad_s3",
            "q_home_rad",
        ):
            if len(getattr(self, name)) != N_JOINTS:
                raise ValueError(f"{name} needs {N_JOINTS} entries")
        if any(lo >= hi for lo, hi in zip(self.joint_lower_rad, self.joint_upper_rad)):
            raise ValueError("every joint lower limit must be below its upper limit")
        for name in ("velocity_limit_rad_s", "acceleration_limit_rad_s2", "jerk_limit_rad_s3"):
            if any(v <= 0.0 for v in getattr(self, name)):
                raise ValueError(f"{name} must be positive")
        if min(self.c2_m, self.c3_m) <= 0.0:
            raise ValueError("upper arm c2 and forearm c3 must be positive")
        if self.links and len(self.links) != N_JOINTS + 1:
            raise ValueError(f"links needs the base and {N_JOINTS} links, got {len(self.links)}")
        k = self.joint_stiffness_nm_per_rad
        if k and (len(k) != N_JOINTS or any(not v > 0.0 for v in k)):
            raise ValueError(f"joint_stiffness_nm_per_rad needs {N_JOINTS} positive entries (or none), got {k}")

    # Derived arrays, read-only, computed once per parameter set.
    @cached_property
    def joint_positions_at_zero_m(self) -> np.ndarray:
        """(6, 3) a point on each joint axis (the link-frame origin) in B at q = 0, metres."""
        a1, a2, b = self.a1_m, self.a2_m, self.b_m
        z2, z3 = self.c1_m + self.c2_m, self.c1_m + self.c2_m + self.c3_m
        out = np.array(
            [
                [0.0, 0.0, 0.0],
                [a1, 0.0, self.c1_m],
                [a1, b, z2],
                [a1 + a2, b, z2],
                [a1 + a2, b, z3],
                [a1 + a2, b, z3 + self.c4_m],
            ]
        )
        out.flags.writeable = False
        return out

    @cached_property
    def joint_offsets_m(self) -> tuple[tuple[float, float, float], ...]:
        """Offset of joint i's point from joint i-1's in link frame L(i-1) (from B for i = 1), metres.

        Constant because the link frames are parallel to B at q = 0; plain floats for the
        scalar kinematics loops.
        """
        P = self.joint_positions_at_zero_m
        prev = np.zeros(3)
        out = []
        for p in P:
            out.append(tuple(float(x) for x in p - prev))
            prev = p
        return tuple(out)

    @cached_property
    def joint_axes_at_zero(self) -> np.ndarray:
        """(6, 3) unit joint axes in B at q = 0 (z, y, y, z, y, z)."""
        out = np.zeros((N_JOINTS, 3))
        out[np.arange(N_JOINTS), _AXIS_INDEX] = 1.0
        out.flags.writeable = False
        return out

    @property
    def axis_index(self) -> tuple[int, ...]:
        """Index (0 = x, 1 = y, 2 = z) of each joint's axis in its link frame."""
        return _AXIS_INDEX

    @cached_property
    def lower(self) -> np.ndarray:
        """Joint lower limits as a read-only array, rad."""
        out = np.array(self.joint_lower_rad, dtype=float)
        out.flags.writeable = False
        return out

    @cached_property
    def upper(self) -> np.ndarray:
        """Joint upper limits as a read-only array, rad."""
        out = np.array(self.joint_upper_rad, dtype=float)
        out.flags.writeable = False
        return out

    @cached_property
    def link_mass_moments(self) -> tuple[tuple[float, float, float, float], ...]:
        """(m, m cx, m cy, m cz) of links 1..6 in their link frames (kg, kg m): what gravity acts on.

        Plain floats for the scalar gravity-torque loop; empty without link data."""
        return tuple(tuple(float(x) for x in link.phi[:4]) for link in self.links[1:])

    @property
    def reach_m(self) -> float:
        """Largest distance of the wrist centre from the shoulder (joint 2), metres."""
        return self.c2_m + math.hypot(self.a2_m, self.c3_m)


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values)


# Datasheet maximum joint speeds of the RX60 (deg/s); the limits below use half of them.
RX60_DATASHEET_VELOCITY_DEG_S = (287.0, 287.0, 319.0, 410.0, 320.0, 700.0)

_RX60_LINKS = (
    LinkParameters(
        "base",
        (Primitive("cylinder", (0.0, 0.0, 0.0), (0.0, 0.0, 0.20), 0.10, 14.0),),
    ),
    LinkParameters(
        "shoulder",  # turret turning about J1, carrying the J2 housing
        (Primitive("capsule", (0.0, 0.0, 0.24), (0.0, 0.0, 0.341), 0.085, 11.0),),
    ),
    LinkParameters(
        "upper_arm",  # J2 to J3, 290 mm
        (Primitive("capsule", (0.0, 0.0, 0.0), (0.0, 0.0, 0.29), 0.065, 8.0),),
    ),
    LinkParameters(
        "elbow",  # J3 housing, turned by J3, carries the J4 drive
        (Primitive("capsule", (0.0, -0.03, 0.0), (0.0, 0.03, 0.0), 0.06, 3.5),),
    ),
    LinkParameters(
        "forearm",  # turned by J4, up to the wrist centre (310 mm from J3)
        (Primitive("capsule", (0.0, 0.0, 0.07), (0.0, 0.0, 0.27), 0.045, 3.5),),
    ),
    LinkParameters(
        "wrist",  # turned by J5 about the wrist centre
        (
            Primitive("capsule", (0.0, -0.035, 0.0), (0.0, 0.035, 0.0), 0.04, 1.0),
            Primitive("cylinder", (0.0, 0.0, 0.0), (0.0, 0.0, 0.055), 0.035, 0.3),
        ),
    ),
    LinkParameters(
        "flange",  # turned by J6; face at the L6 origin
        (Primitive("cylinder", (0.0, 0.0, -0.010), (0.0, 0.0, 0.0), 0.0315, 0.2),),
    ),
)

RX60 = ArmParameters(
    name="rx60",
    # Stäubli RX60 outline: shoulder 341 mm above the mounting face, upper arm 290 mm, forearm
    # 310 mm, flange 65 mm beyond the wrist centre, no shoulder or elbow offset in the arm plane,
    # and a 49 mm lateral offset of the forearm (our reading of published RX60 DH tables; it
    # changes the workspace little but keeps the IK honest about shoulder offsets).
    a1_m=0.0,
    a2_m=0.0,
    b_m=0.049,
    c1_m=0.341,
    c2_m=0.290,
    c3_m=0.310,
    c4_m=0.065,
    # RX60 datasheet ranges, in this module's sign convention.
    joint_lower_rad=_deg(-160.0, -127.5, -134.5, -270.0, -109.5, -270.0),
    joint_upper_rad=_deg(160.0, 127.5, 134.5, 270.0, 120.5, 270.0),
    # Half the datasheet speeds: the controller's safe envelope (the paper's cell ran with reduced
    # dynamics behind a load limiter).
    velocity_limit_rad_s=_deg(*(0.5 * v for v in RX60_DATASHEET_VELOCITY_DEG_S)),
    # Chosen, not datasheet: about 0.3 s to full speed for the main axes, faster for the hand; jerk
    # lets each axis reach full acceleration in 0.07-0.13 s (and leaves room for the hand-joint
    # sinusoids of the excitation trajectory).
    acceleration_limit_rad_s2=(8.0, 8.0, 10.0, 20.0, 20.0, 30.0),
    jerk_limit_rad_s3=(60.0, 60.0, 80.0, 300.0, 300.0, 500.0),
    # Forearm horizontal, flange pointing down, 0.31 m in front of the base axis.
    q_home_rad=(0.0, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0),
    links=_RX60_LINKS,
    # Locked-rotor modes of about 9, 10, 12, 16, 18 and 22 Hz at q_home with the cell's gripper
    # (k = I_link (2 pi f)^2, rounded): a stiff shoulder, a soft hand, as arms of this size are.
    joint_stiffness_nm_per_rad=(1400.0, 5400.0, 2130.0, 200.0, 205.0, 21.0),
)
