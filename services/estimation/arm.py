"""The arm as the controller sees it: RX60 kinematics plus the cell's base and wrist frames, and the
static deflection of its flexible joints.

X_WG(q) = X_WB X_BF(q_link(q)) X_FS X_SG. All poses 4x4, metres.

The joint angles the controller commands and the encoders read are motor angles q; gravity turns each
link beyond its motor by delta = tau(q_link) / k (binpick.robot.deflection), about 3 mm at the TCP
over the bin. With ``compensate_deflection`` (the default) every pose method takes motor angles and
gives the deflected (link-side) pose, and ``ik_gripper`` returns the motor angles that put the
deflected gripper at the requested pose, so ``X_WG(ik_gripper(X)) == X``. Without it the arm is taken
as rigid (q_link = q), as before.

The gravity model: the arm's link mass estimates (binpick.robot.parameters) plus the wrist load of
the nominal cell (JR3 both sides, IMU, gripper housing and jaws) and an optional payload phi in S
(``set_payload``), e.g. a held part's estimate.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.dynamics.load_model import phi_from_body, transform_phi
from binpick.geometry.transforms import inv_X
from binpick.robot.deflection import link_angles, motor_angles
from binpick.robot.errors import JointLimitViolation
from binpick.robot.forward import forward_kinematics, link_frames
from binpick.robot.inverse import inverse_kinematics
from binpick.robot.parameters import RX60, ArmParameters
from binpick.robot.tracking_ik import track_inverse_kinematics


def wrist_phi_F(cell: CellDescription) -> np.ndarray:
    """Nominal phi (10,) in the flange frame F of everything the cell fixes on the flange: the JR3's
    robot side (a cylinder on the flange face, the lower half of the sensor) and the wrist load of
    ``cell.phi_gripper_S`` (JR3 tool side, IMU, housing, jaws). The jaws open and close symmetrically,
    so mass and first moment do not depend on the gap; the inertia is taken with the jaws open."""
    g = cell.gripper
    r, h = 0.5 * g.jr3_diameter_m, g.jr3_height_m
    m_r = g.jr3_mass_robot_side_kg
    i_perp = m_r * (3.0 * r * r + (0.5 * h) ** 2) / 12.0
    # the robot-side half spans z_F 0 .. h/2
    phi_robot_side = phi_from_body(m_r, np.array([0.0, 0.0, 0.25 * h]), np.diag([i_perp, i_perp, 0.5 * m_r * r * r]))
    return phi_robot_side + transform_phi(cell.phi_gripper_S(g.geometry.gap_max_m), cell.X_FS)


# Soft limits: the controller plans this far inside each joint's range. The drives place a late
# command by its age along its velocity and extrapolate missing ones, so a path that rides a limit
# (the analytic IK clips a wrist joint onto it where the wrist absorbs the pose) is carried past it
# and the drives fault: `binpick bench faults` saw joint 6 commanded to -4.7127 rad twice, its
# limit -4.7124, a pushing sweep's wrist at the limit while it moved at 0.1-0.15 rad/s.
SOFT_LIMIT_MARGIN_RAD = float(np.radians(1.0))
# Between two poses of a path the joints move by far less than this (a cycle of a straight line:
# below 0.01 rad; 1 cm of :meth:`ArmModel.check_line`: below 0.1 rad away from singularities); more
# is the IK taking another turn of the wrist where the path leaves a joint's range.
PATH_JUMP_RAD = 0.5
# A straight line at its planned speed may ask this share of a joint's velocity limit (the drives
# refuse 1.1 times it): a depart from a grasp tilted 35 deg passed near the wrist's singularity and
# asked joint 4 for 3.97 rad/s, 1.11 times its 3.58: a drive fault (`binpick bench realtime`, seed 3).
LINE_JOINT_SPEED_SHARE = 0.9


def soft_limited(params: ArmParameters, margin_rad: float = SOFT_LIMIT_MARGIN_RAD) -> ArmParameters:
    """``params`` with every joint's range narrowed by ``margin_rad`` at both ends."""
    return replace(params,
                   joint_lower_rad=tuple(lo + margin_rad for lo in params.joint_lower_rad),
                   joint_upper_rad=tuple(hi - margin_rad for hi in params.joint_upper_rad))


@dataclass
class ArmModel:
    """Kinematics of the cell's arm for the controller (motor angles in, poses in W out).

    Args:
        cell: the nominal cell description (base pose, wrist frames, gripper masses).
        params: arm parameters (kinematics, link masses, joint stiffness).
        compensate_deflection: model the static deflection of the joints (needs the arm's joint
            stiffness); False takes the arm as rigid.
        soft_limit_margin_rad: every pose the IK returns keeps this far inside the joints' ranges
            (``plan_params`` holds the narrowed ranges, which the controller's motions keep to).
    """

    cell: CellDescription
    params: ArmParameters = RX60
    compensate_deflection: bool = True
    soft_limit_margin_rad: float = SOFT_LIMIT_MARGIN_RAD
    plan_params: ArmParameters = field(init=False)
    X_FG: np.ndarray = field(init=False)
    X_GF: np.ndarray = field(init=False)
    X_BW: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.plan_params = soft_limited(self.params, self.soft_limit_margin_rad)
        self.X_FG = self.cell.X_FS @ self.cell.X_SG
        self.X_GF = inv_X(self.X_FG)
        self.X_BW = inv_X(self.cell.X_WB)
        if self.compensate_deflection and not self.params.joint_stiffness_nm_per_rad:
            raise ValueError(f"arm {self.params.name!r} has no joint stiffness to compensate")
        self.g_B = self.X_BW[:3, :3] @ np.array([0.0, 0.0, -9.81])
        self._phi_wrist_F = wrist_phi_F(self.cell)
        self.payload_phi_S: np.ndarray | None = None
        self.phi_tool_F = self._phi_wrist_F.copy()

    def set_payload(self, phi_S: np.ndarray | None) -> None:
        """A load held by the gripper, phi (10,) in S about S's origin (the estimator's convention), or
        None when the gripper is empty; it changes the deflection the poses are computed with (a
        0.8 kg rod about 0.5 mm at the TCP). Set it between motions: inside a Cartesian move the
        motor angles of the next pose would jump by the change (up to about a milliradian)."""
        self.payload_phi_S = None if phi_S is None else np.array(phi_S, dtype=float)
        self.phi_tool_F = self._phi_wrist_F.copy()
        if phi_S is not None:
            self.phi_tool_F += transform_phi(self.payload_phi_S, self.cell.X_FS)

    def q_link(self, q_rad: np.ndarray) -> np.ndarray:
        """Link angles (6,), rad, of the arm at rest with motor angles q_rad (= q_rad when rigid)."""
        if not self.compensate_deflection:
            return np.asarray(q_rad, dtype=float)
        return link_angles(q_rad, self.params, self.phi_tool_F, self.g_B)

    def q_motor(self, q_link_rad: np.ndarray) -> np.ndarray:
        """Motor angles (6,), rad, that hold the links at q_link_rad (= q_link_rad when rigid)."""
        if not self.compensate_deflection:
            return np.asarray(q_link_rad, dtype=float)
        return motor_angles(q_link_rad, self.params, self.phi_tool_F, self.g_B)

    def X_WF(self, q_rad: np.ndarray) -> np.ndarray:
        """Flange pose in W for motor angles q_rad (deflected when compensating)."""
        return self.cell.X_WB @ forward_kinematics(self.q_link(q_rad), self.params)

    def X_WS(self, q_rad: np.ndarray) -> np.ndarray:
        """JR3 sensor frame in W for motor angles q_rad."""
        return self.X_WF(q_rad) @ self.cell.X_FS

    def X_WG(self, q_rad: np.ndarray) -> np.ndarray:
        """Gripper (TCP) frame in W for motor angles q_rad."""
        return self.X_WF(q_rad) @ self.X_FG

    def ik_gripper(self, X_WG: np.ndarray, q_seed_rad: np.ndarray) -> np.ndarray:
        """Motor angles that put the (deflected) gripper frame at X_WG, closest to q_seed (motor
        angles); raises UnreachablePose / JointLimitViolation with the reason."""
        q = inverse_kinematics(self.X_BW @ X_WG @ self.X_GF, self.plan_params, q_seed=q_seed_rad)
        if not self.compensate_deflection:
            return q
        q_m = self.q_motor(q)
        lo, hi = self.plan_params.lower, self.plan_params.upper
        if self._outside_motor_limits(q_m):
            bad = [i + 1 for i in range(6) if not lo[i] <= q_m[i] <= hi[i]]
            raise JointLimitViolation(
                f"the motor angles that hold the deflected arm at the pose leave joint(s) {bad}'s range: "
                f"{np.degrees(q_m[[i - 1 for i in bad]]).round(3).tolist()} deg"
            )
        return q_m

    def ik_gripper_along(self, X_WG: np.ndarray, q_link_last_rad: np.ndarray,
                         q_link_guess_rad: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`ik_gripper` for the next pose of a path: (motor angles, link angles) by Newton steps
        from the last cycle's link angles (:mod:`binpick.robot.tracking_ik`, a third of the
        analytic solver's cost), or by the analytic solver where those do not converge."""
        X_BF = self.X_BW @ X_WG @ self.X_GF
        q = track_inverse_kinematics(X_BF, q_link_last_rad, self.plan_params, q_link_guess_rad)
        if q is None:
            q = inverse_kinematics(X_BF, self.plan_params, q_seed=q_link_last_rad)
        q_m = self.q_motor(q)
        if self.compensate_deflection and self._outside_motor_limits(q_m):
            q_m = self.ik_gripper(X_WG, q_m)  # raises with the reason, or finds another solution
            q = self.q_link(q_m)
        jump = np.abs(q - np.asarray(q_link_last_rad, dtype=float))
        if jump.max() > PATH_JUMP_RAD:
            # the path left the joints' (soft) range, the only solution left another turn of the
            # wrist, or it passes through a singularity
            j = int(np.argmax(jump))
            raise JointLimitViolation(f"the path leaves joint {j + 1}'s range or crosses a singularity: the next "
                                      f"pose needs it {np.degrees(jump[j]):.0f} deg away")
        return q_m, q

    def check_line(self, q_from_rad: np.ndarray, p_to_W_m: np.ndarray, line_speed_mps: float | None = None,
                   step_m: float = 0.01) -> None:
        """Raises JointLimitViolation or UnreachablePose unless the straight line that
        ``primitives.move_linear`` takes from the gripper pose at ``q_from_rad`` to the point
        ``p_to_W_m`` (the orientation kept) stays inside the soft limits with no turn of the wrist,
        and, with ``line_speed_mps``, within LINE_JOINT_SPEED_SHARE of every joint's velocity limit
        at that speed: checked every ``step_m`` before a motion starts, as a line that leaves the
        range half-way, or passes so near a singularity that a joint cannot keep up, cannot be
        followed (the 1 deg margin covers what lies between two samples)."""
        X = self.X_WG(q_from_rad)
        p0 = X[:3, 3].copy()
        delta = np.asarray(p_to_W_m, dtype=float) - p0
        length_m = float(np.linalg.norm(delta))
        n = max(1, int(np.ceil(length_m / step_m)))
        q_link = self.q_link(q_from_rad)
        q_m_last = np.asarray(q_from_rad, dtype=float)
        v_max = LINE_JOINT_SPEED_SHARE * np.asarray(self.params.velocity_limit_rad_s, dtype=float)
        for i in range(1, n + 1):
            X[:3, 3] = p0 + delta * (i / n)
            q_m, q_link = self.ik_gripper_along(X, q_link)
            if line_speed_mps is not None and length_m > 0.0:
                speed = np.abs(q_m - q_m_last) / (length_m / n) * line_speed_mps
                if np.any(speed > v_max):
                    j = int(np.argmax(speed / v_max))
                    raise JointLimitViolation(
                        f"the line passes too near a singularity: joint {j + 1} would turn at {speed[j]:.2f} rad/s "
                        f"at {line_speed_mps:.2f} m/s (limit {self.params.velocity_limit_rad_s[j]:.2f})")
            q_m_last = q_m

    def _outside_motor_limits(self, q_m_rad: np.ndarray) -> bool:
        return bool(((q_m_rad < self.plan_params.lower) | (q_m_rad > self.plan_params.upper)).any())

    def body_points_W(self, q_rad: np.ndarray, samples_per_link: int = 4) -> np.ndarray:
        """Points along the arm's links and on the gripper (N x 3, world), for visibility checks.

        Millimetres of deflection do not matter here: the links are taken at the motor angles."""
        frames = [self.cell.X_WB @ X for X in link_frames(q_rad, self.params)]
        joints = np.array([X[:3, 3] for X in frames])
        t = np.linspace(0.0, 1.0, samples_per_link, endpoint=False)[:, None]
        pts = [joints[i] + t * (joints[i + 1] - joints[i]) for i in range(len(joints) - 1)]
        X_WG = frames[-1] @ self.X_FG
        g = self.cell.gripper.geometry
        half_x = 0.5 * max(g.palm_x_m, g.gap_max_m + 2 * g.jaw_thickness_m)
        half_y = 0.5 * g.palm_y_m
        corners_G = np.array([[sx * half_x, sy * half_y, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, -g.finger_length_m)])
        pts.append((corners_G @ X_WG[:3, :3].T) + X_WG[:3, 3])
        pts.append(joints[-1:])
        return np.vstack(pts)
