"""Draw a recording's scene at one instant from the recording alone: its transforms (``tf``), its
scene and footprint entities and its point cloud, composed into the world and drawn with
matplotlib's 3D axes (no Foxglove needed). ``python -m binpick.viz.draw RUN.mcap OUT.png --at S``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from binpick import keys  # noqa: E402
from binpick.geometry.transforms import apply_X, make_X  # noqa: E402
from binpick.msgs.convert import R_from_quat  # noqa: E402
from binpick.viz.cloud import points_of  # noqa: E402
from binpick.viz.frames import FrameEdge, world_poses  # noqa: E402
from services.recorder.samples import iter_samples  # noqa: E402

_BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


def _X(pose) -> np.ndarray:
    o, p = pose.orientation, pose.position
    return make_X(R_from_quat(o.w, o.x, o.y, o.z), [p.x, p.y, p.z])


def tree_of(tf_msg) -> dict[str, np.ndarray]:
    """X_W<frame> of every frame of one foxglove.FrameTransforms."""
    edges = [FrameEdge(t.parent_frame_id, t.child_frame_id,
                       make_X(R_from_quat(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z),
                              [t.translation.x, t.translation.y, t.translation.z])) for t in tf_msg.transforms]
    return world_poses(edges)


def _rgba(c) -> tuple:
    return (c.r, c.g, c.b, max(c.a, 0.25))


def _draw_entity(ax, entity, X_WE: np.ndarray) -> None:
    for cube in entity.cubes:
        X = X_WE @ _X(cube.pose)
        h = 0.5 * np.array([cube.size.x, cube.size.y, cube.size.z])
        corners = apply_X(X, np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h)
        ax.add_collection3d(Poly3DCollection([corners[list(f)] for f in _BOX_FACES], facecolor=_rgba(cube.color),
                                             edgecolor=(0, 0, 0, 0.15), linewidth=0.2))
    for cyl in entity.cylinders:
        X = X_WE @ _X(cyl.pose)
        a = np.linspace(0, 2 * np.pi, 16)
        r, hz = 0.5 * cyl.size.x, 0.5 * cyl.size.z
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        bottom = apply_X(X, np.column_stack([ring, np.full(len(a), -hz)]))
        top = apply_X(X, np.column_stack([ring, np.full(len(a), hz)]))
        sides = [[bottom[i], bottom[i + 1], top[i + 1], top[i]] for i in range(len(a) - 1)]
        ax.add_collection3d(Poly3DCollection(sides + [top, bottom], facecolor=_rgba(cyl.color), linewidth=0))
    for sphere in entity.spheres:
        p = apply_X(X_WE @ _X(sphere.pose), np.zeros(3))
        ax.scatter(*p, s=30 * max(sphere.size.x / 0.02, 0.3), color=_rgba(sphere.color), depthshade=False)
    for arrow in entity.arrows:
        X = X_WE @ _X(arrow.pose)
        p0, p1 = X[:3, 3], X[:3, 3] + X[:3, 0] * (arrow.shaft_length + arrow.head_length)
        ax.plot(*np.stack([p0, p1]).T, color=_rgba(arrow.color), linewidth=1.5)


def draw(recording: Path, out: Path, at_s: float) -> dict:
    """Draws the instant ``at_s`` (sim time, s) of ``recording`` to ``out``; returns what it drew."""
    at_ns = int(at_s * 1e9)
    tf = scene = footprints = cloud = None
    entities: dict[str, object] = {}
    for s in iter_samples(recording):
        if s.publish_time_ns > at_ns:
            continue
        if s.key.endswith("/" + keys.TRANSFORMS.suffix):
            tf = s
        elif s.key.endswith("/" + keys.SCENE.suffix):
            scene = s
        elif s.key.endswith("/" + keys.VISION_FOOTPRINTS.suffix):
            footprints = s
        elif s.key.endswith("/" + keys.VISION_POINTS.suffix):
            cloud = s
    if tf is None or scene is None:
        raise ValueError(f"{recording} has no transforms or no scene before {at_s} s")
    X_W = tree_of(keys.TRANSFORMS.msg_type.FromString(tf.payload))
    for update in (scene, footprints):
        if update is not None:
            for e in keys.SCENE.msg_type.FromString(update.payload).entities:
                entities[e.id] = e
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    for e in entities.values():
        _draw_entity(ax, e, X_W[e.frame_id])
    n_points = 0
    if cloud is not None:
        msg = keys.VISION_POINTS.msg_type.FromString(cloud.payload)
        p_W = apply_X(X_W[msg.frame_id], points_of(msg).astype(float))
        p_W = p_W[p_W[:, 2] > 0.04]  # the bin's contents and the cell, not the floor beyond
        n_points = len(p_W)
        ax.scatter(p_W[:, 0], p_W[:, 1], p_W[:, 2], s=0.4, c=p_W[:, 2], cmap="turbo", depthshade=False)
    for name in ("gripper_G", "part_O", "kinect_depth_optical"):
        if name in X_W:
            X = X_W[name]
            for k, colour in enumerate("rgb"):
                ax.plot(*np.stack([X[:3, 3], X[:3, 3] + 0.08 * X[:3, k]]).T, color=colour, linewidth=1.2)
            ax.text(*(X[:3, 3] + [0.0, 0.0, 0.03]), name, fontsize=7)
    ax.set_xlim(-0.3, 0.7)
    ax.set_ylim(-0.55, 0.55)
    ax.set_zlim(0.0, 1.2)
    ax.set_box_aspect((1.0, 1.1, 1.2))
    ax.view_init(elev=24, azim=-58)
    ax.set_xlabel("x_W, m")
    ax.set_ylabel("y_W, m")
    ax.set_zlabel("z_W, m")
    ax.set_title(f"{recording.name} at {tf.publish_time_ns * 1e-9:.2f} s sim time: tf, scene, footprints, points", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return {"tf_stamp_s": tf.publish_time_ns * 1e-9, "entities": sorted(entities), "frames": sorted(X_W), "points": n_points}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m binpick.viz.draw", description=__doc__)
    parser.add_argument("recording", type=Path, help="an MCAP recording of the cell (binpick demo's demo.mcap)")
    parser.add_argument("out", type=Path, help="PNG to write")
    parser.add_argument("--at", type=float, default=5.0, help="sim time to draw, s (default: %(default)s)")
    args = parser.parse_args(argv)
    drawn = draw(args.recording, args.out, args.at)
    print(f"{args.out}: tf at {drawn['tf_stamp_s']:.3f} s, {len(drawn['frames'])} frames, {len(drawn['entities'])} entities, "
          f"{drawn['points']} points")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
