"""The cell and the arm as foxglove.SceneUpdate entities, from config/cell.json and the arm's
primitive solids (binpick.robot.parameters), each in the frame it is fixed to (binpick.viz.frames),
frame-locked, so the 3D panel moves the arm with the transforms alone. The jaws are drawn at the
gap the gripper measures; the scene is sent again when that gap changes.
"""
from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from binpick.cell.cell import CellDescription, OpenBox
from binpick.geometry.transforms import make_X
from binpick.robot.parameters import ArmParameters, Primitive
from binpick.viz import frames
from binpick.viz.messages import set_color, set_fox_pose, set_timestamp

CELL_GREY = (0.62, 0.64, 0.66, 1.0)
BIN_BLUE = (0.25, 0.45, 0.75, 0.55)
DROPOFF_GREEN = (0.3, 0.65, 0.35, 0.55)
ARM_ORANGE = (0.95, 0.55, 0.15, 1.0)
WRIST_DARK = (0.25, 0.25, 0.28, 1.0)
JAW_STEEL = (0.75, 0.75, 0.8, 1.0)
MARKER_WHITE = (0.95, 0.95, 0.95, 1.0)


def _R_z_to(u: np.ndarray) -> np.ndarray:
    """A rotation taking z onto the unit vector u (Foxglove cylinders stand along their z)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, u)
    s, c = float(np.linalg.norm(v)), float(z @ u)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = v / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def _entity(update: SceneUpdate, entity_id: str, frame_id: str, stamp_ns: int, **metadata: str) -> SceneEntity:
    e = update.entities.add(id=entity_id, frame_id=frame_id, frame_locked=True)
    set_timestamp(e.timestamp, stamp_ns)
    for k, v in metadata.items():
        e.metadata.add(key=k, value=str(v))
    return e


def add_cube(entity: SceneEntity, X: np.ndarray, size_m, rgba) -> None:
    c = entity.cubes.add()
    set_fox_pose(c.pose, X)
    c.size.x, c.size.y, c.size.z = (float(s) for s in size_m)
    set_color(c.color, rgba)


def add_cylinder(entity: SceneEntity, p_from: np.ndarray, p_to: np.ndarray, radius_m: float, rgba) -> None:
    p0, p1 = np.asarray(p_from, float), np.asarray(p_to, float)
    h = float(np.linalg.norm(p1 - p0))
    c = entity.cylinders.add(bottom_scale=1.0, top_scale=1.0)
    set_fox_pose(c.pose, make_X(_R_z_to((p1 - p0) / h if h > 0 else np.array([0.0, 0.0, 1.0])), 0.5 * (p0 + p1)))
    c.size.x = c.size.y = 2.0 * radius_m
    c.size.z = h
    set_color(c.color, rgba)


def add_sphere(entity: SceneEntity, p: np.ndarray, radius_m: float, rgba) -> None:
    s = entity.spheres.add()
    set_fox_pose(s.pose, make_X(np.eye(3), p))
    s.size.x = s.size.y = s.size.z = 2.0 * radius_m
    set_color(s.color, rgba)


def _add_primitive(entity: SceneEntity, prim: Primitive, rgba) -> None:
    add_cylinder(entity, np.array(prim.p_from_m), np.array(prim.p_to_m), prim.radius_m, rgba)
    if prim.kind == "capsule":
        for p in (prim.p_from_m, prim.p_to_m):
            add_sphere(entity, np.array(p), prim.radius_m, rgba)


def _add_open_box(entity: SceneEntity, box: OpenBox, rgba) -> None:
    """Floor and four walls of an open box, in W."""
    c, (ix, iy), h, t = box.floor_centre_W, box.inner_size_m, box.wall_height_m, box.wall_thickness_m
    floor_t = box.floor_thickness_m or 0.004
    add_cube(entity, make_X(np.eye(3), c - [0, 0, 0.5 * floor_t]), (ix + 2 * t, iy + 2 * t, floor_t), rgba)
    z = c[2] + 0.5 * h
    for sx in (-1, 1):
        add_cube(entity, make_X(np.eye(3), [c[0] + sx * 0.5 * (ix + t), c[1], z]), (t, iy + 2 * t, h), rgba)
    for sy in (-1, 1):
        add_cube(entity, make_X(np.eye(3), [c[0], c[1] + sy * 0.5 * (iy + t), z]), (ix, t, h), rgba)


def jaw_centres_G(gap_m: float, jaw_thickness_m: float, finger_length_m: float) -> np.ndarray:
    """(2, 3) centres of the two jaw boxes in G at inner gap gap_m (jaw 0 on +x_G; tips at z_G = 0)."""
    x = 0.5 * gap_m + 0.5 * jaw_thickness_m
    return np.array([[x, 0.0, -0.5 * finger_length_m], [-x, 0.0, -0.5 * finger_length_m]])


def cell_entities(update: SceneUpdate, cell: CellDescription, stamp_ns: int) -> None:
    """Bin, drop-off, feeder, calibration markers and the camera housing, fixed in the world."""
    _add_open_box(_entity(update, "cell/bin", frames.WORLD, stamp_ns, what="bin"), cell.bin, BIN_BLUE)
    _add_open_box(_entity(update, "cell/dropoff", frames.WORLD, stamp_ns, what="drop-off"), cell.dropoff, DROPOFF_GREEN)
    fd = cell.feeder
    feeder = _entity(update, "cell/feeder", frames.WORLD, stamp_ns, what="feeder", part=fd.part)
    add_cube(feeder, fd.X_WF @ make_X(np.eye(3), fd.base_centre_F), fd.base_size_m, CELL_GREY)
    for centre_F, radius_m in fd.pins:
        p_W = (fd.X_WF @ np.append(centre_F, 1.0))[:3]
        add_cylinder(feeder, p_W - fd.X_WF[:3, 2] * 0.02, p_W + fd.X_WF[:3, 2] * fd.pin_height_m, radius_m, JAW_STEEL)
    markers = _entity(update, "cell/markers", frames.WORLD, stamp_ns, what="calibration markers",
                      names=",".join(m.name for m in cell.markers))
    for m in cell.markers:
        add_cylinder(markers, np.array([m.p_W[0], m.p_W[1], 0.0]), m.p_W, m.radius_m, MARKER_WHITE)
    camera = _entity(update, "cell/kinect", frames.CAMERA, stamp_ns, what="Kinect v1 (optical frame C: z forward)")
    add_cube(camera, make_X(np.eye(3), [0.0, 0.0, -0.02]), (0.28, 0.04, 0.04), WRIST_DARK)


def arm_entities(update: SceneUpdate, cell: CellDescription, params: ArmParameters, stamp_ns: int) -> None:
    """The base and each link as its primitive solids in its own frame; JR3, IMU and the gripper
    housing on the wrist."""
    names = (frames.BASE, *frames.LINKS)
    for frame_id, link in zip(names, params.links):
        e = _entity(update, f"arm/{link.name}", frame_id, stamp_ns, link=link.name, mass_kg=f"{link.mass_kg:.2f}")
        for prim in link.primitives:
            _add_primitive(e, prim, ARM_ORANGE)
    g = cell.gripper
    jr3 = _entity(update, "wrist/jr3", frames.FLANGE, stamp_ns, what="JR3 wrist sensor (S on its tool-side face)")
    add_cylinder(jr3, np.zeros(3), cell.X_FS[:3, 3], 0.5 * g.jr3_diameter_m, WRIST_DARK)
    imu = _entity(update, "wrist/adis", frames.IMU, stamp_ns, what="ADIS16364 IMU")
    add_cube(imu, np.eye(4), g.imu_size_m, (0.2, 0.5, 0.9, 1.0))
    housing = _entity(update, "gripper/housing", frames.JR3, stamp_ns, what="gripper housing")
    add_cube(housing, make_X(np.eye(3), [0.0, 0.0, 0.5 * g.housing_size_m[2]]), g.housing_size_m, WRIST_DARK)


def jaw_entity(update: SceneUpdate, cell: CellDescription, gap_m: float, stamp_ns: int) -> None:
    """The two jaws in G at the measured inner gap (m)."""
    geo = cell.gripper.geometry
    e = _entity(update, "gripper/jaws", frames.GRIPPER, stamp_ns, gap_mm=f"{1000 * gap_m:.1f}")
    for p in jaw_centres_G(gap_m, geo.jaw_thickness_m, geo.finger_length_m):
        add_cube(e, make_X(np.eye(3), p), cell.gripper.jaw_size_m, JAW_STEEL)


def cell_scene(cell: CellDescription, params: ArmParameters, gap_m: float, stamp_ns: int) -> SceneUpdate:
    """The whole scene: cell, arm, wrist and jaws at inner gap gap_m."""
    update = SceneUpdate()
    cell_entities(update, cell, stamp_ns)
    arm_entities(update, cell, params, stamp_ns)
    jaw_entity(update, cell, gap_m, stamp_ns)
    return update


class SceneWriter:
    """The scene for a jaw gap, cheaply: the cell and the arm are built once, each update is the
    jaws at the new gap (first, so the update's stamp is theirs) and a copy of the rest."""

    def __init__(self, cell: CellDescription, params: ArmParameters):
        self.cell = cell
        self._fixed = SceneUpdate()
        cell_entities(self._fixed, cell, 0)
        arm_entities(self._fixed, cell, params, 0)

    def scene(self, gap_m: float, stamp_ns: int) -> SceneUpdate:
        update = SceneUpdate()
        jaw_entity(update, self.cell, gap_m, stamp_ns)
        update.entities.extend(self._fixed.entities)
        return update
