"""Judges a run from ground truth and recorded joint states, apart from the controller's own view.

* Grasp success: a part that lay in the bin when the attempt started lies in the drop-off bin
  ``settle_s`` after the attempt ended.
* Dead time: the time the arm stood still (every joint slower than ``still_rad_s``) between the end
  of one release and the start of the next approach, from the joint states in sim time.
* Cycle time: pick to pick, between consecutive attempt starts.
* Clearing (removed, spilled, left; fits the jaws): :mod:`experiments.clearing` defines them,
  :meth:`GraspEvaluator.clearing` applies them to the run.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.cell import OpenBox
from experiments.clearing import RoundClearing, judge_round
from services.estimation.setpoint import CycleEventOut
from sim.outputs import StepOutput


@dataclass
class Attempt:
    index: int
    start_ns: int
    in_bin: set[str]
    end_ns: int | None = None
    controller_says: str = ""
    success: bool | None = None
    part: str = ""
    target: str = ""  # the part the attempt was on: the first one held, else the one nearest the jaws' lowest point
    _low_z: float = float("inf")
    _near: str = ""


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class GraspEvaluator:
    bin: OpenBox
    dropoff: OpenBox
    settle_s: float = 0.4
    still_rad_s: float = 0.01
    attempts: list[Attempt] = field(default_factory=list)
    _open: Attempt | None = None
    _release_end_ns: int | None = None
    _still_since_ns: int | None = None
    dead_times_s: list[float] = field(default_factory=list)
    _dead_acc_ns: int = 0
    _in_dead_window: bool = False
    _last_stamp_ns: int = 0

    _parts: dict = field(default_factory=dict)
    _com: dict = field(default_factory=dict)
    kinds: dict = field(default_factory=dict)  # part name -> kind (from the truth), for per-kind figures
    phase_log: list[tuple[int, str, str]] = field(default_factory=list)  # (stamp_ns, phase, edge) of every event, for the timeline plot
    start_in_bin: set | None = None  # parts in the bin (and not in the drop-off) at the first truth sample

    def _parts_in(self, box: OpenBox) -> set[str]:
        """Parts whose centre of mass (else frame origin, when no centre came) lies in the box."""
        names = set()
        for name, X in self._parts.items():
            p = self._com.get(name, X[:3, 3])
            if box.contains_xy(p) and box.floor_centre_W[2] - 0.02 < p[2] < box.floor_centre_W[2] + box.wall_height_m + 0.05:
                names.add(name)
        return names

    def on_step(self, out: StepOutput, events: list[CycleEventOut]) -> None:
        """In-process runs: one emulator step with the events the controller emitted in it."""
        self.observe_parts(out.stamp_ns, out.truth.X_WO, out.truth.p_W_com)
        self.kinds = out.truth.kinds
        self.observe_target(out.truth.grasped, out.truth.X_WG)
        self.observe_joints(out.stamp_ns, out.robot.velocity_radps)
        self.observe_events(out.stamp_ns, [(e.phase, e.edge, e.detail) for e in events])

    def observe_parts(self, stamp_ns: int, X_WO: dict, p_W_com: dict | None = None) -> None:
        """True part poses and centres of mass (sim/truth/parts); judges attempts whose settle time
        has passed. A part is in a box when its centre of mass is: a part's frame O may lie off the
        part (a YCB mesh's origin, a piston rod's big-end bore)."""
        self._parts = X_WO
        self._com = p_W_com or {}
        if self.start_in_bin is None:
            self.start_in_bin = self._parts_in(self.bin) - self._parts_in(self.dropoff)
        for a in self.attempts:
            if a.success is None and a.end_ns is not None and stamp_ns >= a.end_ns + int(self.settle_s * 1e9):
                arrived = a.in_bin & self._parts_in(self.dropoff)
                a.success = bool(arrived)
                a.part = ",".join(sorted(arrived))

    def observe_target(self, grasped: str, X_WG: np.ndarray | None) -> None:
        """Which part the open attempt is on (for per-kind figures only; success never depends on it):
        the part in the jaws, else the part nearest below the gripper (when ``X_WG`` is known)."""
        a = self._open
        if a is None or a.end_ns is not None or a.target:
            return
        if grasped:
            a.target = grasped
            return
        if X_WG is None:
            return
        p = X_WG[:3, 3]
        if p[2] < a._low_z and self._parts:
            a._low_z = float(p[2])
            a._near = min(self._parts, key=lambda n: float(np.hypot(*(self._parts[n][:2, 3] - p[:2]))))

    def by_kind(self) -> dict:
        """Attempts and successes per kind of the part attempted (judged attempts only)."""
        out: dict = {}
        for a in self.attempts:
            if a.success is None:
                continue
            kind = self.kinds.get(a.target or a._near, "unknown")
            row = out.setdefault(kind, {"attempts": 0, "successes": 0})
            row["attempts"] += 1
            row["successes"] += int(a.success)
        return out

    def observe_joints(self, stamp_ns: int, qd_rad_s: np.ndarray) -> None:
        """Joint velocities (robot/joint_state) for the dead time: stand-still between release and approach."""
        dt_ns = stamp_ns - self._last_stamp_ns
        self._last_stamp_ns = stamp_ns
        if self._in_dead_window and float(np.max(np.abs(qd_rad_s))) < self.still_rad_s:
            self._dead_acc_ns += dt_ns

    def observe_events(self, stamp_ns: int, events: list[tuple[str, str, str]]) -> None:
        """Cycle events (cycle/events) as (phase, edge, detail)."""
        for phase, edge, detail in events:
            self.phase_log.append((stamp_ns, phase, edge))
            if phase == "attempt" and edge == "start":
                if self._in_dead_window:
                    self.dead_times_s.append(self._dead_acc_ns * 1e-9)
                    self._in_dead_window = False
                self._open = Attempt(len(self.attempts) + 1, stamp_ns, self._parts_in(self.bin) - self._parts_in(self.dropoff))
                self.attempts.append(self._open)
            elif phase == "attempt" and edge == "end" and self._open is not None:
                self._open.end_ns = stamp_ns
                self._open.controller_says = detail
            elif phase == "release" and edge == "end":
                self._in_dead_window = True
                self._dead_acc_ns = 0

    def clearing(self, widths_m: dict, opening_m: float) -> RoundClearing:
        """Where the parts that lay in the bin at the start are at the last truth sample
        (``widths_m``: part name -> narrowest hull width; ``opening_m``: the jaws' usable opening)."""
        return judge_round(self.start_in_bin or set(), self._parts_in(self.bin), self._parts_in(self.dropoff),
                           widths_m, opening_m, self.kinds)

    def pending(self) -> bool:
        return any(a.success is None for a in self.attempts)

    def summary(self) -> dict:
        judged = [a for a in self.attempts if a.success is not None]
        ok = sum(a.success for a in judged)
        starts = [a.start_ns for a in self.attempts]
        cycle_s = np.diff(starts) * 1e-9 if len(starts) > 1 else np.array([])
        lo, hi = wilson_interval(ok, len(judged))
        return {
            "attempts": len(judged),
            "successes": int(ok),
            "success_rate": ok / len(judged) if judged else float("nan"),
            "success_rate_ci95": [lo, hi],
            "cycle_time_s_median": float(np.median(cycle_s)) if cycle_s.size else float("nan"),
            "dead_time_s_median": float(np.median(self.dead_times_s)) if self.dead_times_s else float("nan"),
            "dead_time_s_mean": float(np.mean(self.dead_times_s)) if self.dead_times_s else float("nan"),
            "dead_times_s": [round(t, 6) for t in self.dead_times_s],  # per cycle, to pool runs
            "parts_in_bin_at_end": len(self._parts_in(self.bin)),  # how much of the pile the run cleared
            "parts_in_bin_at_end_by_kind": dict(sorted(Counter(self.kinds.get(n, "?") for n in self._parts_in(self.bin)).items())),
            "parts_in_pile": len(self._parts),
            "controller_failures": sorted({a.controller_says for a in judged if not a.success}),
            "by_kind": self.by_kind(),
        }
