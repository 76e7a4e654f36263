"""The feeder's shuttle: a part that has come to rest on the feeder is carried away to the machine
the feeder serves, so the next part finds the pins free (the paper's cell places rod after rod from
a full bin into one feeder).

A part is taken when its centre of mass has stayed over the feeder's base (its footprint and a
margin, up to a part's length above it), slower than the rest thresholds and touching neither jaw,
for ``dwell_s``. Its pose at that moment is recorded (ground truth, for evaluators: seated or not
is judged from it) and the body leaves the scene: parked far outside the cell, its collisions off
and held there every step, so it touches nothing again.
"""
from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from binpick.cell.cell import Feeder
from binpick.geometry.transforms import inv_X

# A part at rest: its centre of mass moves slower than this (m/s) and turns slower than this (rad/s).
REST_SPEED_MPS = 0.003
REST_TURN_RADPS = 0.05
FOOTPRINT_MARGIN_M = 0.01
ABOVE_BASE_M = 0.15
PARK_W = np.array([20.0, 20.0, 5.0])  # far outside every camera's view; one slot per part
PARK_SPACING_M = 1.0


class FeederShuttle:
    """Watches the parts over the feeder every ``check_every`` steps and takes those at rest.
    ``touching_jaws()``: the bodies in contact with a jaw now (the emulator's contact list).
    ``taken``: part name -> its pose X_WO when the shuttle took it; a new dict on each take, so a
    truth sample that holds the previous one keeps what it saw."""

    def __init__(self, model: mujoco.MjModel, feeder: Feeder, part_body: dict[str, int], touching_jaws: Callable[[], set[int]],
                 dwell_s: float, cycle_s: float, check_every: int = 25):
        self.model = model
        self.X_FW = inv_X(feeder.X_WF)
        self.half_size_F = 0.5 * np.asarray(feeder.base_size_m, float)
        self.base_centre_F = np.asarray(feeder.base_centre_F, float)
        self.part_body = dict(part_body)
        self.touching_jaws = touching_jaws
        self.dwell_steps = max(1, int(round(dwell_s / cycle_s)))
        self.check_every = check_every
        self._joint = {n: int(model.body_jntadr[b]) for n, b in part_body.items()}
        self._resting_since: dict[str, int] = {}
        self.taken: dict[str, np.ndarray] = {}
        self._parked: list[tuple[int, int, np.ndarray]] = []  # (qpos address, dof address, pose)

    def _over_feeder(self, p_W: np.ndarray) -> bool:
        p_F = self.X_FW[:3, :3] @ p_W + self.X_FW[:3, 3] - self.base_centre_F
        h = self.half_size_F
        return bool(abs(p_F[0]) <= h[0] + FOOTPRINT_MARGIN_M and abs(p_F[1]) <= h[1] + FOOTPRINT_MARGIN_M
                    and -h[2] <= p_F[2] <= h[2] + ABOVE_BASE_M)

    def step(self, data: mujoco.MjData, step_index: int) -> None:
        for qadr, dof, pose in self._parked:
            data.qpos[qadr:qadr + 7] = pose
            data.qvel[dof:dof + 6] = 0.0
        if step_index % self.check_every:
            return
        held = None
        for name, body in self.part_body.items():
            if name in self.taken or not self._over_feeder(data.xipos[body]):
                self._resting_since.pop(name, None)
                continue
            dof = int(self.model.jnt_dofadr[self._joint[name]])
            v, w = data.qvel[dof:dof + 3], data.qvel[dof + 3:dof + 6]
            if held is None:
                held = self.touching_jaws()
            if float(np.linalg.norm(v)) > REST_SPEED_MPS or float(np.linalg.norm(w)) > REST_TURN_RADPS or body in held:
                self._resting_since.pop(name, None)
                continue
            since = self._resting_since.setdefault(name, step_index)
            if step_index - since >= self.dwell_steps:
                self._take(data, name)

    def _take(self, data: mujoco.MjData, name: str) -> None:
        m = self.model
        body = self.part_body[name]
        X_WO = np.eye(4)
        X_WO[:3, :3] = data.xmat[body].reshape(3, 3)
        X_WO[:3, 3] = data.xpos[body]
        self.taken = {**self.taken, name: X_WO}
        self._resting_since.pop(name, None)
        for g in range(m.body_geomadr[body], m.body_geomadr[body] + m.body_geomnum[body]):
            m.geom_contype[g] = 0
            m.geom_conaffinity[g] = 0
        j = self._joint[name]
        pose = np.r_[PARK_W + np.array([PARK_SPACING_M * len(self.taken), 0.0, 0.0]), 1.0, 0.0, 0.0, 0.0]
        self._parked.append((int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]), pose))
