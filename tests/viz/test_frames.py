"""The frame tree composes to the arm model's own poses; the fast message writer says the same as
the plain one."""
from __future__ import annotations

import numpy as np
import pytest

from binpick import codec
from binpick.cell.cell import load_cell
from binpick.geometry.transforms import make_X, rot_z
from binpick.msgs.convert import R_from_quat
from binpick.viz import frames
from binpick.viz.frames import FrameEdge, cell_edges, link_edges, static_edges, world_poses
from binpick.viz.messages import FrameTransformsWriter, frame_transforms
from services.estimation.arm import ArmModel

ARM = ArmModel(load_cell())


def _q(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(ARM.params.lower * 0.8, ARM.params.upper * 0.8)


@pytest.mark.parametrize("seed", range(5))
def test_tree_composes_to_the_arm_models_poses(seed):
    q = _q(seed)
    X_GO = make_X(rot_z(0.3), [0.01, -0.02, 0.03])
    X_W = world_poses(cell_edges(ARM.cell, ARM.params, ARM.q_link(q), X_GO))
    np.testing.assert_allclose(X_W[frames.FLANGE], ARM.X_WF(q), atol=1e-12)
    np.testing.assert_allclose(X_W[frames.JR3], ARM.X_WS(q), atol=1e-12)
    np.testing.assert_allclose(X_W[frames.GRIPPER], ARM.X_WG(q), atol=1e-12)
    np.testing.assert_allclose(X_W[frames.PART], ARM.X_WG(q) @ X_GO, atol=1e-12)
    np.testing.assert_allclose(X_W[frames.CAMERA], ARM.cell.X_WC, atol=1e-12)
    assert set(frames.ARM_FRAMES) | {frames.WORLD, frames.CAMERA, frames.PART} == set(X_W)


@pytest.mark.parametrize("seed", range(5))
def test_writer_matches_the_plain_transforms(seed):
    q_link = ARM.q_link(_q(seed))
    X_GO = make_X(rot_z(-1.0), [0.0, 0.0, 0.02])
    writer = FrameTransformsWriter(ARM.cell, ARM.params)
    for part in (None, X_GO, None):
        fast = writer.fill(q_link, part, 123_456_789_012)
        plain = frame_transforms(cell_edges(ARM.cell, ARM.params, q_link, part), 123_456_789_012)
        assert [t.child_frame_id for t in fast.transforms] == [t.child_frame_id for t in plain.transforms]
        for a, b in zip(fast.transforms, plain.transforms):
            assert a.parent_frame_id == b.parent_frame_id
            assert (a.timestamp.seconds, a.timestamp.nanos) == (123, 456_789_012)
            # same rotation (q and -q are one rotation) and translation
            np.testing.assert_allclose(R_from_quat(a.rotation.w, a.rotation.x, a.rotation.y, a.rotation.z),
                                       R_from_quat(b.rotation.w, b.rotation.x, b.rotation.y, b.rotation.z), atol=1e-12)
            np.testing.assert_allclose([a.translation.x, a.translation.y, a.translation.z],
                                       [b.translation.x, b.translation.y, b.translation.z], atol=1e-15)
        assert codec.stamp_ns(codec.decode(type(fast), codec.encode(fast))) == 123_456_789_012


def test_a_tree_with_a_frame_off_the_world_is_refused():
    edges = static_edges(ARM.cell) + [FrameEdge("nowhere", "lost", np.eye(4))]
    with pytest.raises(ValueError, match="lost"):
        world_poses(edges)


def test_links_chain_from_the_base():
    edges = link_edges(np.zeros(6), ARM.params)
    assert [(e.parent, e.child) for e in edges] == list(zip((frames.BASE, *frames.LINKS[:-1]), frames.LINKS))
