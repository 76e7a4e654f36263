"""The pick-and-place program against a kinematic stand-in of the cell: joints follow the command
exactly, the gripper holds a part when it closes around one, the wrist feels gravity. This checks
the controller's logic (pipelining, retries, bin empty, limits) apart from physics; the emulator's
end-to-end tests check it against MuJoCo."""
from __future__ import annotations

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.motion import JointLimits, limit_violations
from services.estimation.programs.unknown_objects import unknown_objects
from services.estimation.sensor_frame import SensorFrame
from services.estimation.vision_link import VisionPose

DT_NS = 2_000_000
G_W = np.array([0.0, 0.0, -9.81])


class KinematicCell:
    """Parts are points with a mass and a top height; a close near one picks it up."""

    def __init__(self, arm: ArmModel, parts: list[tuple[float, float, float, float]], gripper_mass_kg: float = 1.0):
        self.arm = arm
        self.parts = [dict(p_W=np.array([x, y, z]), mass=m) for x, y, z, m in parts]
        self.q = np.array(arm.params.q_home_rad, float)
        self.qd = np.zeros(6)
        self.width = arm.cell.gripper.geometry.gap_max_m
        self.target_width = self.width
        self.held = None
        self.gripper_mass = gripper_mass_kg
        self.placed = 0
        self.step = 0
        self._fk_key, self._X_WF = None, None

    def X_WF(self, q: np.ndarray) -> np.ndarray:
        """The arm model's flange pose at motor angles q, kept for the last joints and payload asked
        for: the stand-in (and its subclasses) need the pose of the same joints several times a step,
        and the deflected arm's pose is most of a step's cost."""
        key = (np.asarray(q, dtype=float).tobytes(), self.arm.phi_tool_F.tobytes(), self.arm.compensate_deflection)
        if key != self._fk_key:
            self._fk_key, self._X_WF = key, self.arm.X_WF(q)
        return self._X_WF

    def X_WS(self, q: np.ndarray) -> np.ndarray:
        return self.X_WF(q) @ self.arm.cell.X_FS  # as ArmModel.X_WS

    def X_WG(self, q: np.ndarray) -> np.ndarray:
        return self.X_WF(q) @ self.arm.X_FG  # as ArmModel.X_WG

    def frame(self) -> SensorFrame:
        R_WS = self.X_WS(self.q)[:3, :3]
        m = self.gripper_mass + (self.held["mass"] if self.held else 0.0)
        f_S = -m * R_WS.T @ G_W  # at (quasi) rest the sensor holds the load up
        g = self.arm.cell.gripper.geometry
        return SensorFrame(
            step=self.step, stamp_ns=self.step * DT_NS, q_rad=self.q.copy(), qd_rad_s=self.qd.copy(),
            force_S_n=f_S, torque_S_nm=np.zeros(3), a_S_jr3_mps2=np.zeros(3), alpha_S_jr3_radps2=np.zeros(3),
            w_I_radps=np.zeros(3), a_I_mps2=np.zeros(3), gripper_width_m=self.width,
            gripper_closed=self.width <= self.target_width + 1e-9 and self.target_width < g.gap_max_m,
            gripper_open=self.width >= g.gap_max_m - 1e-9,
        )

    def apply(self, out) -> None:
        self.qd = (out.position_rad - self.q) / (DT_NS * 1e-9)
        self.q = out.position_rad.copy()
        g = self.arm.cell.gripper.geometry
        if out.gripper == "close":
            tcp = self.X_WG(self.q)[:3, 3]
            near = [p for p in self.parts if np.linalg.norm(p["p_W"][:2] - tcp[:2]) < 0.01 and tcp[2] < p["p_W"][2]]
            self.held = near[0] if near else None
            self.target_width = 0.03 if self.held else g.gap_min_m
        elif out.gripper == "open":
            tcp = self.X_WG(self.q)[:3, 3]
            if self.held is not None and self.arm.cell.dropoff.contains_xy(tcp):
                self.parts.remove(self.held)
                self.placed += 1
            self.held = None  # elsewhere the part falls back where it was
            self.target_width = g.gap_max_m
        self.width += np.clip(self.target_width - self.width, -0.004, 0.004)
        self.step += 1

    def vision(self, request_stamp_ns: int) -> VisionPose:
        in_bin = [p for p in self.parts if p is not self.held]
        if not in_bin:
            return VisionPose("bin empty", request_stamp_ns, request_stamp_ns)
        p = in_bin[0]["p_W"]
        X = np.eye(4)
        X[:3, :3] = np.diag([1.0, -1.0, -1.0])
        X[:3, 3] = p
        return VisionPose("pose", request_stamp_ns, request_stamp_ns + 3 * 33_333_334, X_WG=X, approach_depth_m=0.03)


def run_cell(config: ControllerConfig, parts, max_steps: int = 60000, make_cell=KinematicCell):
    """Run the program against ``make_cell(arm, parts)`` until it finishes: (controller, cell,
    commanded joints, [(stamp_ns, event)])."""
    arm = ArmModel(load_cell())
    cell = make_cell(arm, parts)
    ctl = Controller(arm, config, unknown_objects, lockstep=True)
    qs, events = [], []
    for _ in range(max_steps):
        frame = cell.frame()
        deadline = ctl.vision_deadline_ns()
        if deadline is not None and frame.stamp_ns >= deadline - 10 * DT_NS and ctl.vision.pending_stamp_ns is not None:
            ctl.deliver_vision(cell.vision(ctl.vision.pending_stamp_ns))
        out = ctl.on_frame(frame)
        events.extend((frame.stamp_ns, e) for e in out.events)
        qs.append(out.position_rad)
        cell.apply(out)
        if out.finished:
            break
    return ctl, cell, np.array(qs), events


PARTS = [(0.36, 0.02, 0.09, 0.05), (0.30, -0.05, 0.08, 0.08), (0.42, 0.06, 0.085, 0.03)]


def dead_times(events):
    return [e.dead_time_s for _, e in events if e.phase == "wait_vision" and e.edge == "end"]


def test_pipelined_cycle_clears_the_bin_without_waiting_for_vision():
    ctl, cell, qs, events = run_cell(ControllerConfig(), PARTS)
    assert ctl.finished and ctl.finish_reason == "bin empty"
    assert cell.placed == len(PARTS)
    waits = dead_times(events)
    # the first pose is waited for (nothing to hide it behind); later ones were ready when the place ended
    assert waits[0] > 0 and all(w == 0.0 for w in waits[1:])
    # everything commanded stays within the arm's own limits (free motion plans with a margin below them)
    assert limit_violations(qs, 0.002, JointLimits.of(ctl.arm.params), tolerance=1e-2) == []


def test_sequential_baseline_waits_for_vision_every_cycle():
    ctl, cell, _, events = run_cell(ControllerConfig(sequential=True), PARTS)
    assert cell.placed == len(PARTS)
    waits = dead_times(events)
    assert len(waits) == len(PARTS) + 1 and all(w > 0.1 for w in waits)


def test_same_inputs_give_identical_events():
    a = run_cell(ControllerConfig(), PARTS[:2])[3]
    b = run_cell(ControllerConfig(), PARTS[:2])[3]
    assert [(t, e.phase, e.edge, e.detail, e.dead_time_s) for t, e in a] == [(t, e.phase, e.edge, e.detail, e.dead_time_s) for t, e in b]


def test_a_grasp_that_holds_nothing_is_retried_and_counted():
    # a "part" the gripper cannot hold (massless): the jaws close fully, the attempt fails, the run stops
    ctl, cell, _, events = run_cell(ControllerConfig(max_consecutive_failures=2), [(0.36, 0.0, 0.09, 0.0)])
    failed = [e for _, e in events if e.phase == "attempt" and e.edge == "end" and e.detail.startswith("failed")]
    assert len(failed) == 2
    assert "failed attempts in a row" in ctl.finish_reason
