"""Drop positions of the unknown-object program: spread over the drop-off bin's floor, inside it."""
from types import SimpleNamespace

import numpy as np

from binpick.cell.cell import load_cell
from services.estimation.config import ControllerConfig
from services.estimation.programs.unknown_objects import DROP_PATTERN, dropoff_pose


def test_drop_positions_are_distinct_inside_the_dropoff_and_cycle():
    cell = load_cell()
    ctl = SimpleNamespace(arm=SimpleNamespace(cell=cell), config=ControllerConfig())
    box = cell.dropoff
    centre = dropoff_pose(ctl)
    assert np.allclose(centre[:3, 3], box.floor_centre_W + [0.0, 0.0, ctl.config.dropoff_height_m])
    assert np.allclose(centre[:3, :3] @ [0, 0, 1], [0, 0, -1])  # approach axis down
    n = len(DROP_PATTERN)
    xy = np.array([dropoff_pose(ctl, i)[:2, 3] for i in range(n)])
    assert np.allclose(xy[0], box.floor_centre_W[:2])
    assert len({tuple(np.round(p, 4)) for p in xy}) == n
    # a quarter of the inner size from the walls at most: a part up to half the bin wide stays inside
    rel = np.abs(xy - box.floor_centre_W[:2])
    assert np.all(rel <= 0.25 * np.asarray(box.inner_size_m) + 1e-12)
    assert np.allclose(dropoff_pose(ctl, n)[:3, 3], dropoff_pose(ctl, 0)[:3, 3])
