"""Build the work cell's MJCF: arm (flexible joints, servos), JR3, ADIS, gripper, bin, feeder, drop-off,
markers, Kinect camera and parts.

Collision groups (contype/conaffinity bits): world 1, parts 2, robot 4. Parts touch everything, the
robot touches world and parts but not itself, static world geoms don't touch each other.
Visual-only geoms are in group 2 and touch nothing; collision hulls of meshes are in group 3 (not
rendered, so the depth camera sees the surface mesh).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from binpick.cell.cell import CellDescription
from binpick.dynamics.load_model import inertia_about_com, phi_from_body
from binpick.robot.parameters import ArmParameters, Primitive
from binpick.geometry.transforms import rot_vec
from sim.calibration import TrueArm, TrueCell
from sim.config import PhysicsConfig
from sim.parts.spec import PartSpec

WORLD = 'contype="1" conaffinity="2"'
PART = 'contype="2" conaffinity="7"'
ROBOT = 'contype="4" conaffinity="3"'
VISUAL = 'contype="0" conaffinity="0" group="2" mass="0"'

# MuJoCo's camera looks along its -z with y up; the optical frame C looks along +z with y down.
R_MJCAM_C = np.diag([1.0, -1.0, -1.0])


def f(v) -> str:
    """Numbers as an MJCF attribute string."""
    return " ".join(f"{float(x):.12g}" for x in np.ravel(v))


def quat(R: np.ndarray) -> str:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return f(q)


def box_inertia(mass_kg: float, size_m: np.ndarray) -> np.ndarray:
    a, b, c = (float(s) for s in size_m)
    return mass_kg / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def inertial_xml(phi: np.ndarray) -> str:
    """<inertial> element of a body from its phi in the body frame."""
    m = phi[0]
    c = phi[1:4] / m
    I = inertia_about_com(phi)
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return f'<inertial pos="{f(c)}" mass="{m:.12g}" fullinertia="{f(full)}"/>'


def true_gripper_fixed_phi_S(cell: CellDescription, truth: TrueCell) -> np.ndarray:
    """True phi in S of the JR3 tool side, IMU and housing (the emulator's rigid wrist load)."""
    g = cell.gripper
    h_half = 0.5 * g.jr3_height_m
    r = 0.5 * g.jr3_diameter_m
    m_s = g.jr3_mass_tool_side_kg
    i_perp = m_s * (3.0 * r * r + h_half * h_half) / 12.0
    phi = phi_from_body(m_s, np.array([0.0, 0.0, -0.5 * h_half]), np.diag([i_perp, i_perp, 0.5 * m_s * r * r]))
    I_h = box_inertia(truth.housing_mass_kg, g.housing_size_m) * np.diag(truth.housing_inertia_scale)
    phi = phi + phi_from_body(truth.housing_mass_kg, truth.housing_com_S, I_h)
    phi = phi + phi_from_body(g.imu_mass_kg, truth.X_SI[:3, 3], box_inertia(g.imu_mass_kg, g.imu_size_m),
                              truth.X_SI[:3, :3])
    return phi


@dataclass(frozen=True)
class CellModelSpec:
    """Everything the MJCF is generated from."""

    cell: CellDescription
    truth: TrueCell
    arm: ArmParameters
    physics: PhysicsConfig
    parts: tuple[PartSpec, ...] = ()
    with_arm: bool = True

    @property
    def true_cell(self) -> CellDescription:
        """The cell with the truth's geometry (the nominal one for a truth made without it)."""
        return self.truth.cell if self.truth.cell is not None else self.cell

    @property
    def true_arm(self) -> TrueArm:
        return self.truth.arm if self.truth.arm is not None else TrueArm.nominal(self.arm)


def _link_geoms(link, phi: np.ndarray | None = None) -> list[str]:
    """The link's solids; with phi, its inertia is that (the truth's) and the solids only its shape."""
    out = [] if phi is None else [inertial_xml(phi)]
    for p in link.primitives:
        out.append(
            f'<geom type="{p.kind}" fromto="{f(p.p_from_m)} {f(p.p_to_m)}" size="{p.radius_m:.12g}" '
            f'mass="{p.mass_kg:.12g}" {ROBOT} rgba="0.85 0.55 0.2 1"/>'
        )
    return out


def _wrist_xml(spec: CellModelSpec) -> list[str]:
    """JR3 (robot side as a geom of link 6, tool side as its own body), ADIS, housing and jaws."""
    cell, truth, phys = spec.cell, spec.truth, spec.physics
    g = cell.gripper
    geo = g.geometry
    r, h = 0.5 * g.jr3_diameter_m, g.jr3_height_m
    X_FS, X_SG = cell.X_FS, spec.true_cell.X_SG
    out = [
        f'<geom name="jr3_robot_side" type="cylinder" pos="0 0 {h / 4:.12g}" size="{r:.12g} {h / 4:.12g}" '
        f'mass="{g.jr3_mass_robot_side_kg:.12g}" {ROBOT} rgba="0.3 0.3 0.35 1"/>',
        f'<body name="jr3_tool" pos="{f(X_FS[:3, 3])}" quat="{quat(X_FS[:3, :3])}">',
        inertial_xml(true_gripper_fixed_phi_S(cell, truth)),
        '<site name="jr3_S" size="0.005"/>',
        f'<site name="adis_I" pos="{f(truth.X_SI[:3, 3])}" quat="{quat(truth.X_SI[:3, :3])}" size="0.004"/>',
        f'<site name="tcp_G" pos="{f(X_SG[:3, 3])}" quat="{quat(X_SG[:3, :3])}" size="0.004"/>',
        f'<geom name="jr3_tool_side" type="cylinder" pos="0 0 {-h / 4:.12g}" size="{r:.12g} {h / 4:.12g}" '
        f'{ROBOT} rgba="0.3 0.3 0.35 1"/>',
        f'<geom name="housing" type="box" pos="0 0 {0.5 * g.housing_size_m[2]:.12g}" '
        f'size="{f(0.5 * g.housing_size_m)}" {ROBOT} rgba="0.25 0.35 0.6 1"/>',
        f'<geom name="imu" type="box" pos="{f(truth.X_SI[:3, 3])}" quat="{quat(truth.X_SI[:3, :3])}" '
        f'size="{f(0.5 * g.imu_size_m)}" {ROBOT} rgba="0.1 0.1 0.1 1"/>',
    ]
    t, w, L = g.jaw_size_m
    fr = f(phys.jaw_friction)
    stroke = 0.5 * (geo.gap_max_m - geo.gap_min_m)
    for name, sign in (("jaw_a", 1.0), ("jaw_b", -1.0)):
        p_G = np.array([sign * (0.5 * geo.gap_min_m + 0.5 * t), 0.0, -0.5 * L])
        p_S = X_SG[:3, :3] @ p_G + X_SG[:3, 3]
        out += [
            f'<body name="{name}" pos="{f(p_S)}" quat="{quat(X_SG[:3, :3])}">',
            f'<joint name="{name}" type="slide" axis="{f([sign, 0.0, 0.0])}" range="0 {stroke:.12g}" '
            f'damping="{g.jaw_damping_nspm:.12g}" armature="{phys.jaw_armature_kg:.12g}" limited="true" '
            f'solreflimit="{f(phys.jaw_solref)}" solimplimit="0.99 0.999 0.001"/>',
            f'<geom name="{name}" type="box" size="{f([t / 2, w / 2, L / 2])}" mass="{g.jaw_mass_kg:.12g}" '
            f'{ROBOT} condim="4" friction="{fr}" solref="{f(phys.jaw_solref)}" solimp="{f(phys.jaw_solimp)}" '
            f'priority="1" rgba="0.7 0.7 0.75 1"/>',
            "</body>",
        ]
    out.append("</body>")
    return out


def _jr3_robot_side_phi(cell: CellDescription) -> np.ndarray:
    """phi in L6 of the JR3's robot side (the cylinder below S that ``_wrist_xml`` puts on link 6)."""
    g = cell.gripper
    r, h = 0.5 * g.jr3_diameter_m, g.jr3_height_m
    return Primitive("cylinder", (0.0, 0.0, 0.0), (0.0, 0.0, h / 2), r, g.jr3_mass_robot_side_kg).phi()


def _arm_xml(spec: CellModelSpec) -> list[str]:
    arm, phys = spec.arm, spec.physics
    true_arm = spec.true_arm
    X_WB = spec.true_cell.X_WB
    A = arm.joint_axes_at_zero
    out = [f'<body name="link0" pos="{f(X_WB[:3, 3])}" quat="{quat(X_WB[:3, :3])}">']
    out += _link_geoms(arm.links[0])
    for i in range(6):
        rel = true_arm.joint_offsets_m[i]
        # the encoder's zero error: the link sits turned by it about its own axis at qpos = 0
        zero = f' quat="{quat(rot_vec(A[i] * true_arm.joint_zero_rad[i]))}"' if true_arm.joint_zero_rad[i] else ""
        rng = f"{arm.lower[i]:.12g} {arm.upper[i]:.12g}"
        jname = f"j{i + 1}"
        if phys.flexible_joints:
            out += [
                f'<body name="rotor{i + 1}" pos="{f(rel)}">',
                '<inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/>',
                f'<joint name="{jname}" axis="{f(A[i])}" range="{rng}" limited="true" '
                f'armature="{phys.rotor_inertia_kgm2[i]:.12g}"/>',
                f'<body name="link{i + 1}" pos="0 0 0"{zero}>',
                f'<joint name="{jname}_flex" axis="{f(A[i])}" stiffness="1" damping="0"/>',
            ]
        else:
            out += [
                f'<body name="link{i + 1}" pos="{f(rel)}"{zero}>',
                f'<joint name="{jname}" axis="{f(A[i])}" range="{rng}" limited="true" '
                f'armature="{phys.rotor_inertia_kgm2[i]:.12g}"/>',
            ]
        phi = true_arm.link_phi[i + 1]
        if i == 5:  # the JR3's robot side is a geom of link 6 (see _wrist_xml): its mass counts there
            phi = phi + _jr3_robot_side_phi(spec.cell)
        out += _link_geoms(arm.links[i + 1], phi)
    out += _wrist_xml(spec)
    for i in range(6):
        out.append("</body>")
        if phys.flexible_joints:
            out.append("</body>")
    out.append("</body>")
    return out


def _open_box_xml(name: str, box, rgba: str, stand: bool) -> list[str]:
    c = box.floor_centre_W
    hx, hy = 0.5 * box.inner_size_m
    wt, wh = box.wall_thickness_m, box.wall_height_m
    out = []
    ft = box.floor_thickness_m
    if stand and c[2] > ft:
        # Floor and stand as one solid box down to the ground: a part hitting a thin floor plate hard
        # could end up more than half-way through it, where the contact pushes it down into the
        # stand and it stays stuck (seen: piston rods 7-13 mm into the floor in a third of the piles).
        ft = float(c[2])
    if ft > 0.0:
        out.append(f'<geom name="{name}_floor" type="box" pos="{f(c - [0, 0, ft / 2])}" '
                   f'size="{f([hx + wt, hy + wt, ft / 2])}" {WORLD} rgba="{rgba}"/>')
    zc = c[2] + wh / 2
    for k, (dx, dy, sx, sy) in enumerate(
        ((hx + wt / 2, 0, wt / 2, hy + wt), (-hx - wt / 2, 0, wt / 2, hy + wt),
         (0, hy + wt / 2, hx, wt / 2), (0, -hy - wt / 2, hx, wt / 2))
    ):
        out.append(f'<geom name="{name}_wall{k}" type="box" pos="{f([c[0] + dx, c[1] + dy, zc])}" '
                   f'size="{f([sx, sy, wh / 2])}" {WORLD} rgba="{rgba}"/>')
    return out


def _world_xml(spec: CellModelSpec) -> list[str]:
    cell, truth = spec.true_cell, spec.truth
    fr = f(spec.physics.world_friction)
    out = [f'<geom name="floor" type="plane" size="2 2 0.1" {WORLD} rgba="0.8 0.8 0.8 1" friction="{fr}"/>',
           '<light name="sun" pos="0.4 0 2.5" dir="0 0 -1" directional="true" castshadow="false"/>']
    out += _open_box_xml("bin", cell.bin, "0.2 0.45 0.25 1", stand=True)
    out += _open_box_xml("dropoff", cell.dropoff, "0.5 0.2 0.2 1", stand=False)
    for m in cell.markers:
        hz = 0.5 * m.p_W[2]
        out.append(f'<geom name="marker_{m.name}" type="cylinder" pos="{f([m.p_W[0], m.p_W[1], hz])}" '
                   f'size="{m.radius_m:.12g} {hz:.12g}" {WORLD} rgba="1 1 1 1"/>')
    out += _feeder_xml(cell)
    cam = cell.camera
    R_W_mj = truth.X_WC[:3, :3] @ R_MJCAM_C
    # principalpixel is the image centre's offset from the principal point, (W-1)/2 - cx in index
    # units (measured: a point on the optical axis renders at column (W-1)/2 - principalpixel[0]).
    pp = [(cam.width - 1) / 2.0 - cam.cx, (cam.height - 1) / 2.0 - cam.cy]
    out.append(
        f'<camera name="kinect" pos="{f(truth.X_WC[:3, 3])}" quat="{quat(R_W_mj)}" '
        f'resolution="{cam.width} {cam.height}" sensorsize="{cam.width * 1e-5:.12g} {cam.height * 1e-5:.12g}" '
        f'focalpixel="{cam.fx:.12g} {cam.fy:.12g}" principalpixel="{f(pp)}"/>'
    )
    return out


# The feeder's pins end in a chamfer (as a machine's locating pins do): a part released within
# clearance + chamfer of its seat slides onto the pins. The chamfer is a frustum of flat facets
# (boxes whose outer faces lie in the cone's tangent planes) on a straight stub, capped by a
# cylinder: primitives only, no mesh.
FEEDER_PIN_CHAMFER_M = 0.004      # height of the chamfer
FEEDER_PIN_CHAMFER_DEG = 45.0     # its slope from the horizontal
FEEDER_PIN_FACETS = 16


def _feeder_xml(cell: CellDescription, chamfer_m: float = FEEDER_PIN_CHAMFER_M, chamfer_deg: float = FEEDER_PIN_CHAMFER_DEG,
                facets: int = FEEDER_PIN_FACETS) -> list[str]:
    """The feeder fixture: its base block and the pins (straight stub, chamfered tip) in F."""
    fd = cell.feeder
    R, p = fd.X_WF[:3, :3], fd.X_WF[:3, 3]
    out = [f'<geom name="feeder_base" type="box" pos="{f(R @ fd.base_centre_F + p)}" quat="{quat(R)}" '
           f'size="{f(0.5 * fd.base_size_m)}" {WORLD} rgba="0.3 0.3 0.6 1"/>']
    top_F = fd.base_centre_F[2] + 0.5 * fd.base_size_m[2]
    rgba = 'rgba="0.6 0.6 0.8 1"'
    beta = np.deg2rad(chamfer_deg)
    for k, (c_F, r) in enumerate(fd.pins):
        c = min(chamfer_m, fd.pin_height_m - 0.002)  # keep a 2 mm straight stub
        run = min(c / np.tan(beta), 0.5 * r)            # the chamfer's radial run
        h_stub = fd.pin_height_m - c
        stub = np.array([c_F[0], c_F[1], top_F + 0.5 * h_stub])
        out.append(f'<geom name="feeder_pin{k}" type="cylinder" pos="{f(R @ stub + p)}" quat="{quat(R)}" '
                   f'size="{r:.12g} {0.5 * h_stub:.12g}" {WORLD} {rgba}/>')
        z0 = top_F + h_stub  # where the chamfer starts
        core = np.array([c_F[0], c_F[1], z0 + 0.5 * c])
        out.append(f'<geom name="feeder_pin{k}_tip" type="cylinder" pos="{f(R @ core + p)}" quat="{quat(R)}" '
                   f'size="{r - run:.12g} {0.5 * c:.12g}" {WORLD} {rgba}/>')
        half_t = 0.5 * min(run, h_stub * np.cos(beta))  # facet thickness: stays inside stub and core
        for j in range(facets):
            th = 2.0 * np.pi * j / facets
            u = np.array([np.cos(th), np.sin(th), 0.0])
            n = np.sin(beta) * u + np.cos(beta) * np.array([0.0, 0.0, 1.0])  # outward-up facet normal
            t = np.array([-np.sin(th), np.cos(th), 0.0])                       # tangential
            up = np.cross(n, t)                                                # up the slope
            mid = np.array([c_F[0], c_F[1], 0.0]) + (r - 0.5 * run) * u + np.array([0.0, 0.0, z0 + 0.5 * c])
            centre = mid - half_t * n
            R_facet = np.column_stack([n, t, up])
            size = [half_t, r * np.tan(np.pi / facets), 0.5 * np.hypot(c, run)]
            out.append(f'<geom name="feeder_pin{k}_facet{j}" type="box" pos="{f(R @ centre + p)}" '
                       f'quat="{quat(R @ R_facet)}" size="{f(size)}" {WORLD} {rgba}/>')
    return out


def part_xml(p: PartSpec, friction: tuple[float, float, float]) -> list[str]:
    R, t = p.X_WO[:3, :3], p.X_WO[:3, 3]
    fr = f(friction)
    out = [f'<body name="{p.name}" pos="{f(t)}" quat="{quat(R)}">', f'<freejoint name="{p.name}"/>']
    group = "" if p.prims_visible else ' group="3"'
    for k, g in enumerate(p.prims):
        out.append(
            f'<geom name="{p.name}_g{k}" type="{g.kind}" size="{f(g.size)}" pos="{f(g.pos_O)}" '
            f'quat="{quat(g.R_OL)}" density="{p.density_kg_m3:.12g}" {PART}{group} friction="{fr}" rgba="{f(g.rgba)}"/>'
        )
    for k, m in enumerate(p.meshes):
        mesh = f"{p.name}_m{k}"
        if m.role == "visual":
            out.append(f'<geom name="{mesh}" type="mesh" mesh="{mesh}" {VISUAL} rgba="{f(p.rgba)}"/>')
        elif m.role == "collision":
            out.append(f'<geom name="{mesh}" type="mesh" mesh="{mesh}" density="{p.density_kg_m3:.12g}" '
                       f'{PART} group="3" friction="{fr}" rgba="{f(p.rgba)}"/>')
        else:
            out.append(f'<geom name="{mesh}" type="mesh" mesh="{mesh}" density="{p.density_kg_m3:.12g}" '
                       f'{PART} friction="{fr}" rgba="{f(p.rgba)}"/>')
    out.append("</body>")
    return out


def build_mjcf(spec: CellModelSpec) -> tuple[str, dict]:
    """MJCF text and asset dict {file name: bytes} of the cell with its parts."""
    phys = spec.physics
    assets = {}
    mesh_assets = []
    for p in spec.parts:
        assets.update(p.assets)
        for k, m in enumerate(p.meshes):
            mesh_assets.append(f'<mesh name="{p.name}_m{k}" file="{m.asset}" scale="{f([m.scale] * 3)}"/>')
    cam = spec.cell.camera
    extent = 2.0
    body = ["<worldbody>"] + _world_xml(spec)
    if spec.with_arm:
        body += _arm_xml(spec)
    for p in spec.parts:
        body += part_xml(p, phys.part_friction)
    body.append("</worldbody>")
    eq, act, sens = [], [], []
    if spec.with_arm:
        eq = ['<equality><joint joint1="jaw_b" joint2="jaw_a" polycoef="0 1 0 0 0" solref="0.002 1" solimp="0.95 0.99 0.001"/></equality>']
        act = ["<actuator>"]
        for i in range(6):
            act.append(f'<general name="a{i + 1}" joint="j{i + 1}" gainprm="1" biasprm="0 -1 -1" biastype="affine"/>')
        act += ['<motor name="jaw_a" joint="jaw_a"/>', '<motor name="jaw_b" joint="jaw_b"/>', "</actuator>"]
        sens = ["<sensor>", '<force name="jr3_force" site="jr3_S"/>', '<torque name="jr3_torque" site="jr3_S"/>',
                '<accelerometer name="jr3_acc" site="jr3_S"/>', '<gyro name="jr3_gyro" site="jr3_S"/>',
                '<gyro name="adis_gyro" site="adis_I"/>', '<accelerometer name="adis_acc" site="adis_I"/>']
        sens += [f'<jointpos name="enc{i + 1}" joint="j{i + 1}"/>' for i in range(6)]
        sens += [f'<jointvel name="vel{i + 1}" joint="j{i + 1}"/>' for i in range(6)]
        sens.append("</sensor>")
    xml = "\n".join(
        [
            '<mujoco model="binpick_cell">',
            '<compiler angle="radian" autolimits="true"/>',
            f'<option timestep="{phys.timestep_s:.12g}" integrator="{phys.integrator}" cone="{phys.cone}" '
            f'impratio="{phys.impratio:.12g}" iterations="{phys.solver_iterations}" '
            f'noslip_iterations="{phys.noslip_iterations}" sleep_tolerance="{phys.sleep_tolerance:.12g}" '
            f'gravity="0 0 -9.81"><flag sleep="{"enable" if phys.sleep else "disable"}"/></option>',
            f'<statistic extent="{extent}" center="0.3 0 0.4"/>',
            # No multisampling (it would blend depths across edges) and no shadows: cheap on llvmpipe.
            f'<visual><global offwidth="{cam.width}" offheight="{cam.height}"/><quality offsamples="0" shadowsize="0"/>'
            f'<map znear="{spec.cell.camera_znear_m / extent:.12g}" zfar="{spec.cell.camera_zfar_m / extent:.12g}"/></visual>',
            "<asset>", *mesh_assets, "</asset>",
            *body, *eq, *act, *sens,
            "</mujoco>",
        ]
    )
    return xml, assets
