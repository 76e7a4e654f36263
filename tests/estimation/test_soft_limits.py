"""The controller plans inside soft limits: every pose its IK returns keeps SOFT_LIMIT_MARGIN_RAD
inside each joint's range, so the drives' placing of a late command along its velocity cannot carry
a setpoint past a limit (joint 6 at -4.7127 rad against -4.7124 faulted the drives twice in
`binpick bench faults`)."""

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.robot import RX60, JointLimitViolation
from services.estimation.arm import SOFT_LIMIT_MARGIN_RAD, ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.service import out_of_reach

ARM = ArmModel(load_cell())
LO, HI = RX60.lower, RX60.upper
Q_HOME = np.array(RX60.q_home_rad)


def within_soft_limits(q: np.ndarray) -> bool:
    return bool(np.all(q >= LO + SOFT_LIMIT_MARGIN_RAD - 1e-12) and np.all(q <= HI - SOFT_LIMIT_MARGIN_RAD + 1e-12))


@pytest.mark.parametrize("side", [-1, 1])
def test_a_wrist_turn_next_to_its_limit_is_taken_a_full_turn_away(side):
    q = Q_HOME.copy()
    q[5] = (HI[5] if side > 0 else LO[5]) - side * 0.5 * SOFT_LIMIT_MARGIN_RAD  # inside the range, not the soft range
    X = ARM.X_WG(q)
    q_ik = ARM.ik_gripper(X, q)
    assert within_soft_limits(q_ik)
    assert q_ik[5] == pytest.approx(q[5] - side * 2 * np.pi, abs=1e-3)
    np.testing.assert_allclose(ARM.X_WG(q_ik), X, atol=1e-7)
    with pytest.raises(JointLimitViolation, match="joint 6"):  # a path that got there cannot go on by a turn
        ARM.ik_gripper_along(X, ARM.q_link(q))


def test_a_pose_only_reachable_inside_the_margin_is_refused():
    q = Q_HOME.copy()
    q[4] = HI[4] - 0.5 * SOFT_LIMIT_MARGIN_RAD  # joint 5 has no second turn; its flipped wrist is beyond the lower limit
    with pytest.raises(JointLimitViolation):
        ARM.ik_gripper(ARM.X_WG(q), q)


def line_from_next_to_a_limit(direction_y: float) -> tuple[np.ndarray, np.ndarray]:
    """(q at the start, the end point): a 6 cm line in y with joint 6 just inside its soft range, which
    moving in -y turns further towards its limit."""
    q = Q_HOME.copy()
    q[5] = LO[5] + 1.2 * SOFT_LIMIT_MARGIN_RAD
    return q, ARM.X_WG(q)[:3, 3] + np.array([0.0, 0.06 * direction_y, 0.0])


@pytest.mark.parametrize("direction_y", [1.0, -1.0])
def test_a_straight_line_never_turns_the_wrist_nor_leaves_the_margin(direction_y):
    q, p_end = line_from_next_to_a_limit(direction_y)
    X = ARM.X_WG(q)
    q_link, q_last = ARM.q_link(q), q
    refused = False
    for s in np.linspace(0.0, 1.0, 301):
        X[:3, 3] = (1 - s) * ARM.X_WG(q)[:3, 3] + s * p_end
        try:
            q_m, q_link = ARM.ik_gripper_along(X, q_link)
        except JointLimitViolation as exc:
            assert "joint 6" in str(exc)
            refused = True
            break
        assert within_soft_limits(q_m)
        assert np.abs(q_m - q_last).max() < 0.05  # was: joint 6 a full turn round in one step
        q_last = q_m
    assert refused == (direction_y < 0)


def test_the_line_check_refuses_before_the_motion_what_the_motion_could_not_follow():
    ARM.check_line(*line_from_next_to_a_limit(1.0))
    with pytest.raises(JointLimitViolation):
        ARM.check_line(*line_from_next_to_a_limit(-1.0))


def test_the_controller_plans_to_the_soft_limits_and_reads_the_arm_to_its_range():
    ctl = Controller(ARM, ControllerConfig(), program=lambda ctl: iter(()))
    np.testing.assert_allclose(ctl.limits.lower_rad, LO + SOFT_LIMIT_MARGIN_RAD)
    np.testing.assert_allclose(ctl.limits.upper_rad, HI - SOFT_LIMIT_MARGIN_RAD)
    from binpick.msgs.v1 import sensors_pb2

    at_limit = sensors_pb2.JointState(position_rad=list(HI))  # an arm at its limit is read, not refused
    assert out_of_reach(at_limit, ARM.params.lower, ARM.params.upper) is None


def test_a_straight_line_that_leaves_the_range_half_way_stops_there_in_a_running_cell():
    """A line no check vetted (the controller's own checks would refuse it): it stops on its last
    pose inside the range and returns "unreachable"; before, the IK took the wrist a full turn
    round in one cycle (a jump the drives refuse), and with the new refusal the program raised."""
    from experiments.inproc_cell import sensor_frame_of
    from services.estimation.primitives import move_joints, move_linear
    from sim.commands import Command, JointCommand
    from sim.config import EmulatorConfig
    from sim.emulator import CellEmulator

    q_start, p_end = line_from_next_to_a_limit(-1.0)
    seen = {}

    def program(ctl):
        seen["joints"] = yield from move_joints(ctl, q_start)
        X = ctl.arm.X_WG(ctl.setpoint.position_rad)
        X[:3, 3] = p_end
        seen["line"] = yield from move_linear(ctl, X)
        seen["q_end"] = ctl.setpoint.position_rad.copy()
        return "program ended"

    emulator = CellEmulator(EmulatorConfig(depth=False, seed=1, perfect_calibration=True))
    ctl = Controller(ARM, ControllerConfig(), program, lockstep=True)
    o = emulator.last_output
    for _ in range(6000):
        out = ctl.on_frame(sensor_frame_of(o))
        if ctl.finished:
            break
        o = emulator.step(Command(JointCommand(out.step, out.position_rad, out.velocity_rad_s, out.reset_fault,
                                               out.acceleration_rad_s2)))
    assert ctl.finish_reason == "program ended"
    assert seen["joints"] == "done" and seen["line"] == "unreachable"
    assert within_soft_limits(seen["q_end"])
    assert ctl.counters["lines_stopped_at_a_limit"] == 1


def test_a_line_past_the_wrists_singularity_is_refused_at_speed_and_taken_slowly():
    """Near the wrist's singularity a straight line turns joints 4 and 6 fast: at the line's speed
    a joint past its limit is a line the drives refuse (a tilted grasp's depart: joint 4 at 1.11
    times its limit, a drive fault); refused before it starts, or taken if slow enough."""
    q = Q_HOME.copy()
    q[4] = np.radians(8.0)  # the wrist nearly straight: joints 4 and 6 nearly aligned
    X = ARM.X_WG(q)
    # sideways across the singularity
    p_end = X[:3, 3] + 0.06 * X[:3, :3] @ np.array([0.0, 1.0, 0.0])
    with pytest.raises(JointLimitViolation, match="singularity"):
        ARM.check_line(q, p_end, line_speed_mps=0.25)
    ARM.check_line(q, p_end)  # the range alone: no objection
