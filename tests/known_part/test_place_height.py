"""The place pose is raised so the jaw tips stay above the feeder's pin tops (known geometry)."""
from types import SimpleNamespace

import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.programs.known_parts import above_pins

CELL = load_cell()


def test_place_pose_is_raised_above_the_pin_tops_only_when_lower():
    ctl = SimpleNamespace(arm=SimpleNamespace(cell=CELL))
    fd = CELL.feeder
    z_top = fd.X_WF[2, 3] + fd.base_centre_F[2] + 0.5 * fd.base_size_m[2] + fd.pin_height_m  # F axes are W's
    X = np.eye(4)
    X[:3, 3] = [0.05, -0.42, z_top - 0.003]
    X_up = above_pins(ctl, X, margin_m=0.0005)
    assert abs(X_up[2, 3] - (z_top + 0.0005)) < 1e-12
    np.testing.assert_array_equal(X_up[:2, 3], X[:2, 3])
    X[2, 3] = z_top + 0.01
    np.testing.assert_array_equal(above_pins(ctl, X), X)
