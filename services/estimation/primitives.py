"""Manipulation primitives (the paper's ref. [21]): small generator programs, one cycle per yield.

Each returns an outcome string when it ends. Joint motion goes through ruckig; straight-line motion
along the camera's optical axis is a one-dimensional ruckig profile mapped through inverse
kinematics, so the gripper approaches exactly along the viewing direction.
"""
from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig

from binpick.robot.errors import RobotKinematicsError
from services.estimation.controller import Controller
from services.estimation.motion import JointLimits, MotionSample, SinusoidalExcitation

Cycles = Generator[None, None, str]


def hold(ctl: Controller, cycles: int = 1) -> Cycles:
    """Keep the current setpoint at rest for ``cycles`` cycles."""
    sp = ctl.setpoint
    ctl.setpoint = MotionSample(sp.position_rad, np.zeros(6), np.zeros(6))
    for _ in range(cycles):
        yield
    return "done"


def wait_s(ctl: Controller, duration_s: float) -> Cycles:
    return (yield from hold(ctl, max(1, int(round(duration_s / ctl.config.dt_s)))))


def move_joints(
    ctl: Controller,
    q_target_rad: np.ndarray,
    limits: JointLimits | None = None,
    superposition: SinusoidalExcitation | None = None,
    abort: Callable[[], bool] | None = None,
) -> Cycles:
    """Jerk-limited, time-optimal joint motion to ``q_target_rad``; with ``superposition`` the
    offsets are added on top (the base motion then runs within ``limits``, which must leave room for
    them). ``abort`` is asked every cycle; when it says True the motion stops being commanded at the
    state reached (position, velocity, acceleration), so the caller can retarget in the same cycle."""
    motion = ctl.motion
    motion.reset_state(ctl.setpoint)
    motion.set_limits(limits or ctl.limits)
    motion.set_target(q_target_rad)
    t0 = ctl.now_ns
    first = True
    while True:
        base = motion.step()
        if first:
            duration = motion.duration_s
            first = False
        if superposition is not None:
            t = (ctl.now_ns - t0) * 1e-9 + ctl.config.dt_s
            dq, dqd, dqdd, _ = superposition.sample(t, duration_s=duration)
            ctl.setpoint = MotionSample(base.position_rad + dq, base.velocity_rad_s + dqd, base.acceleration_rad_s2 + dqdd)
        else:
            ctl.setpoint = base
        finished = motion.finished
        yield
        if ctl.resumed_from_hold:  # stopped short by the drives: the rest from where they hold
            return (yield from move_joints(ctl, q_target_rad, limits, superposition, abort))
        if finished:
            return "done"
        if abort is not None and abort():
            return "aborted"


def move_linear(
    ctl: Controller,
    X_WG_target: np.ndarray,
    watch_contact_n: float | None = None,
    f_ref_S_n: np.ndarray | None = None,
    speed_scale: float = 1.0,
    brake_jerk_scale: float = 4.0,
) -> Cycles:
    """Straight-line motion of the gripper frame to ``X_WG_target`` (same orientation as now).

    With ``watch_contact_n`` the force is compared with ``f_ref_S_n`` (the tared wrench at rest)
    every cycle; a deviation above it is an unexpected contact: the motion stops as fast as the
    Cartesian limits allow, ``ctl.contact_X_WG`` keeps the pose commanded when it was felt, and the
    primitive returns "contact"; a line that leaves the joints' range half-way (none that
    ``ArmModel.check_line`` passed) stops where it does and returns "unreachable". The brake's
    jerk is ``brake_jerk_scale`` times the linear limit: 4 stays within the joints' limits on the
    vertical approach; a horizontal sweep low over the bin floor stretches the arm, where 4 put
    joint 2 at 2.7 times its jerk limit (use 1 there)."""
    cfg = ctl.config
    q_prev = ctl.setpoint.position_rad.copy()
    X_start = ctl.arm.X_WG(q_prev)
    delta = X_WG_target[:3, 3] - X_start[:3, 3]
    length = float(np.linalg.norm(delta))
    if length < 1e-6:
        return "done"
    direction = delta / length
    R = X_start[:3, :3]
    otg = Ruckig(1, cfg.dt_s)
    inp, out = InputParameter(1), OutputParameter(1)
    inp.current_position, inp.target_position = [0.0], [length]
    inp.max_velocity = [cfg.linear_speed_mps * speed_scale]
    inp.max_acceleration = [cfg.linear_acceleration_mps2]
    inp.max_jerk = [cfg.linear_jerk_mps3]
    qd_prev = ctl.setpoint.velocity_rad_s.copy()
    q_link = q_link_before = ctl.arm.q_link(q_prev)
    stopping = False
    X = np.eye(4)
    X[:3, :3] = R
    while True:
        result = otg.update(inp, out)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig failed on a linear move: {result}")
        s = out.new_position[0]
        out.pass_to_input(inp)
        X[:3, 3] = X_start[:3, 3] + s * direction
        # each cycle's pose from the last one's (the last step extrapolated as the first guess)
        guess = 2.0 * q_link - q_link_before
        q_link_before = q_link
        try:
            q, q_link = ctl.arm.ik_gripper_along(X, q_link, guess)
        except RobotKinematicsError as exc:
            # a line no check_line vetted leaves the joints' range half-way: stop on the last pose
            # (at speed the drives refuse the stop, and their fault's recovery takes over)
            ctl.event("motion", "instant", f"straight line stopped: {exc}")
            ctl.count("lines_stopped_at_a_limit")
            ctl.setpoint = MotionSample(q_prev, np.zeros(6), np.zeros(6))
            yield
            return "unreachable"
        qd = (q - q_prev) / cfg.dt_s
        qdd = (qd - qd_prev) / cfg.dt_s
        ctl.setpoint = MotionSample(q, qd, qdd)
        q_prev, qd_prev = q, qd
        finished = result == Result.Finished
        if finished:
            ctl.setpoint = MotionSample(q, np.zeros(6), np.zeros(6))
        yield
        if ctl.resumed_from_hold:
            if stopping:  # braking after a contact: the drives' hold stopped the arm already
                return "contact"
            # stopped short by the drives: the rest of the line from where they hold
            return (yield from move_linear(ctl, X_WG_target, watch_contact_n, f_ref_S_n, speed_scale, brake_jerk_scale))
        if finished:
            return "contact" if stopping else "done"
        if watch_contact_n is not None and not stopping:
            deviation = float(np.linalg.norm(ctl.frame.force_S_n - f_ref_S_n))
            if deviation > watch_contact_n:
                ctl.count("contacts")
                ctl.contact_X_WG = X.copy()
                stopping = True
                # Brake to rest along the line with braking limits (velocity interface: no overshoot).
                inp.control_interface = ControlInterface.Velocity
                inp.target_velocity = [0.0]
                inp.target_acceleration = [0.0]
                # harder than a normal stop, still within what the joints may do (checked in tests)
                inp.max_acceleration = [1.5 * cfg.linear_acceleration_mps2]
                inp.max_jerk = [brake_jerk_scale * cfg.linear_jerk_mps3]


def grip(ctl: Controller, action: str) -> Cycles:
    """Open or close the gripper and wait until it reports the new state (or the timeout)."""
    ctl.command_gripper(action)
    yield from hold(ctl)
    limit = int(round(ctl.config.gripper_timeout_s / ctl.config.dt_s))
    for _ in range(limit):
        if (action == "close" and ctl.frame.gripper_closed) or (action == "open" and ctl.frame.gripper_open):
            return "done"
        yield
    ctl.count(f"gripper_{action}_timeouts")
    return "timeout"


def measure_force(ctl: Controller, cycles: int) -> Generator[None, None, np.ndarray]:
    """Mean JR3 force (S, N) over ``cycles`` cycles at rest, after settling."""
    yield from wait_s(ctl, ctl.config.settle_s)
    total = np.zeros(3)
    for _ in range(cycles):
        yield
        total += ctl.frame.force_S_n
    return total / cycles
