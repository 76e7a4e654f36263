"""Is the bin cleared? The definitions every experiment judges a round by, from ground truth.

* A part **fits the jaws** when the narrowest width of the convex hull of what it collides with,
  over all directions, is at most the jaws' usable opening: the gripper's ``gap_max_m`` (80 mm for
  the cell's parallel-jaw gripper), the widest part the open jaws can close around.
* A part is **removed** when it lay in the bin at the start of the round and lies in the drop-off
  at its end (two parts carried over in one grasp are two parts removed).
* A part that left the bin any other way (on the floor, on a wall, still in the jaws at the end) is
  a **spill**; a spill is not removed.
* ``declutter_rate`` = parts removed / parts in the bin at the start; ``declutter_rate_graspable``
  = parts that fit the jaws and were removed / parts in the bin at the start that fit the jaws.

Rounds are pooled by summing their parts; the 95% intervals of the two rates come from a seeded
bootstrap over rounds (parts of one round are not independent draws), that of the grasp success
rate is the Wilson interval over attempts (:func:`experiments.evaluator.wilson_interval`).
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from binpick.cell.gripper import GripperGeometry
from sim.parts.geometry import collision_points_O, narrowest_width_m
from sim.parts.spec import PartSpec

BOOTSTRAP_RESAMPLES = 4000
BOOTSTRAP_SEED = 16


def jaw_opening_m(gripper: GripperGeometry) -> float:
    """The jaws' usable opening (m): the widest a part may be and still fit between the open jaws."""
    return float(gripper.gap_max_m)


def part_widths_m(parts: Iterable[PartSpec]) -> dict[str, float]:
    """Part name -> the narrowest width of its convex hull (m); it does not depend on the pose."""
    return {p.name: narrowest_width_m(collision_points_O(p)) for p in parts}


@dataclass(frozen=True)
class RoundClearing:
    """Where each part that lay in the bin at the start of a round ended up."""

    start: tuple[str, ...]     # in the bin at the start
    removed: tuple[str, ...]   # of those, in the drop-off at the end
    spilled: tuple[str, ...]   # of those, neither in the bin nor in the drop-off at the end
    left: tuple[str, ...]      # of those, still in the bin at the end
    fits: Mapping[str, bool]   # part name -> fits the jaws
    width_mm: Mapping[str, float]
    kinds: Mapping[str, str]

    @property
    def fitting(self) -> tuple[str, ...]:
        return tuple(n for n in self.start if self.fits.get(n, False))

    @property
    def removed_fitting(self) -> tuple[str, ...]:
        return tuple(n for n in self.removed if self.fits.get(n, False))

    def to_dict(self) -> dict:
        return {"parts_at_start": len(self.start), "removed": len(self.removed), "spilled": len(self.spilled),
                "left": len(self.left), "fit_the_jaws": len(self.fitting), "removed_that_fit": len(self.removed_fitting),
                "spilled_parts": list(self.spilled),
                "left_by_kind": dict(sorted(Counter(self.kinds.get(n, "?") for n in self.left).items())),
                "too_wide": {n: round(self.width_mm[n], 1) for n in self.start if not self.fits.get(n, False)}}


def judge_round(start_in_bin: Iterable[str], in_bin_at_end: Iterable[str], in_dropoff_at_end: Iterable[str],
                widths_m: Mapping[str, float], opening_m: float, kinds: Mapping[str, str]) -> RoundClearing:
    """The definitions applied to one round: where the parts that lay in the bin at the start are now.
    A part in the drop-off counts as removed even if it still overlaps the bin's footprint."""
    start = sorted(set(start_in_bin))
    dropoff = set(in_dropoff_at_end)
    in_bin = set(in_bin_at_end) - dropoff
    removed = [n for n in start if n in dropoff]
    left = [n for n in start if n in in_bin]
    spilled = [n for n in start if n not in dropoff and n not in in_bin]
    fits = {n: widths_m[n] <= opening_m for n in start}
    return RoundClearing(tuple(start), tuple(removed), tuple(spilled), tuple(left), fits,
                         {n: 1000.0 * widths_m[n] for n in start}, dict(kinds))


def _ratio(num: np.ndarray, den: np.ndarray) -> float:
    d = float(den.sum())
    return float(num.sum()) / d if d else float("nan")


def bootstrap_ratio_ci95(num: np.ndarray, den: np.ndarray, resamples: int = BOOTSTRAP_RESAMPLES,
                         seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """95% percentile interval of sum(num) / sum(den) over rounds resampled with replacement."""
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    if len(num) == 0 or den.sum() == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    idx = rng.integers(len(num), size=(resamples, len(num)))
    n, d = num[idx].sum(axis=1), den[idx].sum(axis=1)
    r = np.divide(n, d, out=np.full(resamples, np.nan), where=d > 0)
    lo, hi = np.nanpercentile(r, [2.5, 97.5])
    return (float(lo), float(hi))


def pool_rounds(rounds: list[RoundClearing], opening_m: float) -> dict:
    """The clearing figures of several rounds, summed over their parts."""
    start = np.array([len(r.start) for r in rounds])
    removed = np.array([len(r.removed) for r in rounds])
    fitting = np.array([len(r.fitting) for r in rounds])
    removed_fitting = np.array([len(r.removed_fitting) for r in rounds])
    left_by_kind: Counter = Counter()
    for r in rounds:
        left_by_kind.update(r.kinds.get(n, "?") for n in r.left)
    return {
        "jaw_opening_mm": round(1000.0 * opening_m, 1),
        "rounds": len(rounds),
        "parts_at_start": int(start.sum()),
        "parts_removed": int(removed.sum()),
        "parts_fit_the_jaws": int(fitting.sum()),
        "parts_removed_that_fit": int(removed_fitting.sum()),
        "spills": int(sum(len(r.spilled) for r in rounds)),
        "parts_left": int(sum(len(r.left) for r in rounds)),
        "declutter_rate": _ratio(removed, start),
        "declutter_rate_ci95": list(bootstrap_ratio_ci95(removed, start)),
        "declutter_rate_graspable": _ratio(removed_fitting, fitting),
        "declutter_rate_graspable_ci95": list(bootstrap_ratio_ci95(removed_fitting, fitting)),
        "rounds_cleared": int(sum(1 for r in rounds if not r.left)),
        "parts_left_by_kind": dict(sorted(left_by_kind.items())),
    }


def finish_category(controller_reason: str, bin_empty: bool) -> str:
    """How a round ended, for counting: "bin empty" when the truth says so (whatever vision replied
    last), else the controller's reason without its details in brackets."""
    if bin_empty:
        return "bin empty"
    return controller_reason.split(" (")[0] if controller_reason else "?"
