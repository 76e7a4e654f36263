"""Named scenarios: a seeded pile in the bin, the arm parked out of the camera's view.

``build(name, seed)`` gives a ready :class:`CellEmulator`. Names: the pile types of
:mod:`sim.piles` ("identical_metal" is the paper's bin of piston rods), "empty", and "user" with
``objects_dir``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.piles import PILE_TYPES, make_pile
from sim.scenes import Q_PARK_RAD

SCENARIOS = ("empty",) + PILE_TYPES
DEFAULT_PARTS = {"identical_metal": 12, "mixed_metal": 15, "toys": 15, "all_mixed": 15, "blobs": 12, "user": 12}


def build(name: str, seed: int, config: EmulatorConfig | None = None, n_parts: int | None = None,
          objects_dir: str | Path | None = None, depth: str = "sync",
          q_init_rad: np.ndarray | None = None, depth_sink=None, objects_scale: float = 1.0,
          blob_set: str = "tuning", arrangement: str = "pile", feeder_dwell_s: float | None = None) -> CellEmulator:
    """An emulator for scenario ``name`` with ``seed`` (the config's seed is replaced by it);
    ``objects_scale``, ``blob_set`` and ``arrangement`` as :func:`sim.piles.make_pile` takes them,
    ``feeder_dwell_s`` as :class:`CellEmulator` does."""
    config = replace(config if config is not None else EmulatorConfig(), seed=seed)
    parts = ()
    if name != "empty":
        pile = make_pile(name, seed, n_parts or DEFAULT_PARTS[name], objects_dir=objects_dir,
                         objects_scale=objects_scale, blob_set=blob_set, arrangement=arrangement)
        parts = pile.parts
    q = np.array(Q_PARK_RAD) if q_init_rad is None else q_init_rad
    return CellEmulator(config, parts=parts, q_init_rad=q, depth=depth, depth_sink=depth_sink, feeder_dwell_s=feeder_dwell_s)
