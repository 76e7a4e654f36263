"""The place's seat search against a kinematic stand-in: a rod whose small end came down beside its
pin rests on the pin (the wrist feels the fixture carry part of its weight, 0.14 m out from the TCP);
the gripper turns about the big pin's axis, lifted clear, and comes down again until that is no
longer so. A rod pressed down on both pins (carried nearer its centre of mass) is left alone."""
from __future__ import annotations

import numpy as np

from binpick.cell.cell import load_cell
from binpick.geometry.transforms import rot_z
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.primitives import move_joints, move_linear
from services.estimation.programs.known_parts import SEAT_SUPPORT_MAX_N, lowered, measure_wrench, seat_by_turning
from tests.controller.test_cycle_logic import G_W, KinematicCell

CELL = load_cell()


class FeederCell(KinematicCell):
    """Holds a rod; below ``pin_top_m`` above the place height the small pin carries 4 N of it
    unless the gripper's angle about z lies within ``capture_deg`` of ``seat_yaw_rad``."""

    def __init__(self, arm, X_place, seat_yaw_rad, capture_deg=1.2):
        super().__init__(arm, [])
        self.held = dict(mass=0.8)
        self.X_place, self.seat_yaw, self.capture = X_place, seat_yaw_rad, np.deg2rad(capture_deg)
        self.pin_top_m = 0.006
        self.pin_force_n, self.pin_lever_m = 4.0, 0.14  # the small pin's, 0.14 m from the big one

    def yaw(self):
        X = self.X_WG(self.q)
        return float(np.arctan2(X[1, 0], X[0, 0]))

    def frame(self):
        f = super().frame()
        X = self.X_WG(self.q)
        off = abs(np.angle(np.exp(1j * (self.yaw() - self.seat_yaw))))
        if X[2, 3] < self.X_place[2, 3] + self.pin_top_m and off > self.capture:
            R_WS = self.X_WS(self.q)[:3, :3]
            F_pin_W = np.array([0.0, 0.0, self.pin_force_n])
            f.force_S_n[:] = R_WS.T @ (-(self.gripper_mass + 0.8) * G_W - F_pin_W)
            f.torque_S_nm[:] = R_WS.T @ -np.cross(np.array([self.pin_lever_m, 0.0, 0.0]), F_pin_W)
        return f

    def apply(self, out):
        self.qd = (out.position_rad - self.q) / 2e-3
        self.q = out.position_rad.copy()
        self.step += 1


def _run(seat_offset_deg, lever_m=0.14):
    arm = ArmModel(CELL)
    X_place = np.eye(4)
    X_place[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X_place[:3, 3] = CELL.feeder.X_WF[:3, 3] + np.array([0.0, 0.0, 0.03])
    yaw0 = float(np.arctan2(X_place[1, 0], X_place[0, 0]))
    cell = FeederCell(arm, X_place, yaw0 + np.deg2rad(seat_offset_deg))
    cell.pin_lever_m = lever_m
    found = []

    def program(ctl):
        yield from move_joints(ctl, ctl.arm.ik_gripper(lowered(X_place, 0.05), ctl.setpoint.position_rad))
        w_ref = yield from measure_wrench(ctl, ctl.config.tare_cycles)
        yield from move_linear(ctl, X_place)
        found.append((yield from seat_by_turning(ctl, w_ref, X_place, 30.0)))
        return "done"

    ctl = Controller(arm, ControllerConfig(), program, lockstep=True)
    for _ in range(40000):
        out = ctl.on_frame(cell.frame())
        cell.apply(out)
        if out.finished:
            break
    return found[0], cell, yaw0


def test_a_rod_down_on_both_pins_is_left_as_it_is():
    result, cell, yaw0 = _run(0.0)
    assert result == ""
    assert abs(cell.yaw() - yaw0) < 1e-6


def test_a_rod_two_and_a_half_degrees_off_is_turned_onto_its_pins():
    result, cell, yaw0 = _run(-2.5)
    assert result.startswith("down on the pins after turning -2 deg"), result
    assert abs(np.rad2deg(cell.yaw() - yaw0) + 2.0) < 0.3  # +-1 deg tried first: still carried
    # down at the place height again, nothing carried
    assert abs(cell.X_WG(cell.q)[2, 3] - cell.X_place[2, 3]) < 1e-3


def test_a_rod_pressed_down_on_both_pins_is_not_turned():
    # the fixture carries it near its centre of mass (42 mm out), not at the small pin
    result, cell, yaw0 = _run(-2.5, lever_m=0.042)
    assert result == ""
    assert abs(cell.yaw() - yaw0) < 1e-6


def test_a_rod_out_of_reach_of_the_search_says_so():
    result, _, _ = _run(6.0)
    assert result.startswith("still on the small pin"), result
    assert SEAT_SUPPORT_MAX_N < 4.0
