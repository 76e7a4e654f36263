"""Commands: a refused setpoint faults and the arm holds still; late and missing commands are held
and counted; the gripper's pneumatic delay."""

import numpy as np

from sim.commands import Command, FaultCode, GripperCommand, JointCommand
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator

CFG = EmulatorConfig(depth=False, seed=1)


def _hold(e, n, q):
    return [e.step(Command(JointCommand(e.step_index, q))) for _ in range(n)]


def test_setpoint_past_a_joint_limit_is_refused_and_the_arm_holds():
    e = CellEmulator(CFG)
    q0 = e.last_output.robot.setpoint_rad.copy()
    _hold(e, 20, q0)
    enc0 = e.last_output.robot.position_rad.copy()
    bad = q0.copy()
    bad[1] = e.arm.upper[1] + 0.01  # beyond joint 2's upper limit
    o = e.step(Command(JointCommand(e.step_index, bad)))
    assert o.robot.fault.code == FaultCode.JOINT_LIMIT
    assert "joint 2" in o.robot.fault.message
    assert o.robot.commands_refused == 1
    np.testing.assert_array_equal(o.robot.setpoint_rad, q0)
    # Further commands are refused until one resets the fault; the arm does not move meanwhile.
    outs = [e.step(Command(JointCommand(e.step_index, q0 + 0.001))) for _ in range(100)]
    assert all(x.robot.fault.code == FaultCode.JOINT_LIMIT for x in outs)
    assert outs[-1].robot.commands_refused == 101
    assert np.abs(outs[-1].robot.position_rad - enc0).max() < 1e-4
    o = e.step(Command(JointCommand(e.step_index, q0, reset_fault=True)))
    assert o.robot.fault.code == FaultCode.NONE
    assert e.n_faults == 1  # one fault, however many commands it refused (the stats key's drive_faults)
    e.step(Command(JointCommand(e.step_index, bad)))
    assert e.n_faults == 2


def test_jump_no_drive_could_follow_is_refused_without_teleport():
    e = CellEmulator(CFG)
    q0 = e.last_output.robot.setpoint_rad.copy()
    _hold(e, 10, q0)
    jump = q0.copy()
    jump[0] += 0.2  # 100 rad/s for one cycle
    o = e.step(Command(JointCommand(e.step_index, jump)))
    assert o.robot.fault.code == FaultCode.VELOCITY_JUMP
    assert "joint 1" in o.robot.fault.message
    outs = _hold(e, 50, jump)
    assert np.abs(outs[-1].robot.position_rad[0] - q0[0]) < 1e-4
    malformed = e.step(Command(JointCommand(e.step_index, np.array([np.nan] * 6), reset_fault=True)))
    assert malformed.robot.fault.code == FaultCode.MALFORMED


def test_late_and_missing_commands_hold_the_last_setpoint_and_are_counted():
    e = CellEmulator(CFG)
    q0 = e.last_output.robot.setpoint_rad.copy()
    v = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])  # joint 6 at 0.5 rad/s
    q = q0.copy()
    for _ in range(50):  # ramp up within the acceleration limit
        q = q + v * 0.002 * min(1.0, (e.step_index + 1) / 40.0)
        e.step(Command(JointCommand(e.step_index, q)))
    held = e.last_output.robot.setpoint_rad.copy()
    o = e.step(Command(JointCommand(e.step_index - 1, q + v * 0.002)))  # names an old step: late
    assert o.robot.commands_held == 1
    np.testing.assert_array_equal(o.robot.setpoint_rad, held)
    o = e.step(None)  # nothing arrived
    assert o.robot.commands_held == 2
    np.testing.assert_array_equal(o.robot.setpoint_rad, held)
    # The next on-time command continues the trajectory (three cycles on): accepted, no fault.
    o = e.step(Command(JointCommand(e.step_index, held + 3 * v * 0.002)))
    assert o.robot.fault.code == FaultCode.NONE
    assert o.robot.commands_held == 2 and o.robot.commands_refused == 0
    np.testing.assert_allclose(o.robot.setpoint_rad, held + 3 * v * 0.002)


def test_gripper_closes_after_the_valve_delay_and_reports_its_phase():
    e = CellEmulator(CFG)
    q = e.last_output.robot.setpoint_rad.copy()
    w0 = e.last_output.gripper.width_m
    assert e.last_output.gripper.phase == "open"
    widths, phases = [], []
    for n in range(150):
        g = GripperCommand(close=True) if n == 0 else None
        o = e.step(Command(JointCommand(e.step_index, q), g))
        widths.append(o.gripper.width_m)
        phases.append(o.gripper.phase)
    widths = np.array(widths)
    delay_steps = int(e.cell.gripper.valve_delay_s / e.cycle_s)
    assert np.all(widths[: delay_steps - 1] >= w0 - 1e-4)  # valve dead time: jaws still on their stops
    assert phases[0] == "closing" and phases[-1] == "closed"
    assert abs(widths[-1] - e.cell.gripper.geometry.gap_min_m) < 5e-4
    t_closed = (np.argmax(np.array(phases) == "closed") + 1) * e.cycle_s
    assert 0.02 < t_closed < 0.3


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from binpick.robot.parameters import RX60  # noqa: E402
from sim.commands import check_setpoint  # noqa: E402

_LO, _HI = np.array(RX60.lower), np.array(RX60.upper)
_V, _A = np.array(RX60.velocity_limit_rad_s), np.array(RX60.acceleration_limit_rad_s2)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6), st.lists(st.floats(-0.9, 0.9), min_size=6, max_size=6),
       st.integers(0, 5), st.floats(1.01, 3.0))
def test_check_setpoint_accepts_followable_and_refuses_the_rest(frac, vfrac, j, over):
    q_last = _LO + np.array(frac) * (_HI - _LO)
    v = np.array(vfrac) * _V
    dt = 0.002
    # Moving at v and going on at v: accepted.
    assert check_setpoint(q_last + v * dt, None, q_last, v, _LO, _HI, _V, _A, dt, 1.1, 2.0, 0).code == FaultCode.NONE
    # Past a joint limit: refused as JOINT_LIMIT, whatever the motion.
    bad = q_last.copy()
    bad[j] = _HI[j] + (over - 1.0)
    assert check_setpoint(bad, None, q_last, v, _LO, _HI, _V, _A, dt, 1.1, 2.0, 0).code == FaultCode.JOINT_LIMIT
    # Faster than the velocity limit times the margin: refused as VELOCITY_JUMP.
    fast = q_last.copy()
    step = 1.1 * over * _V[j] * dt
    fast[j] = q_last[j] + (step if q_last[j] + step < _HI[j] else -step)
    f = check_setpoint(fast, None, q_last, np.zeros(6), _LO, _HI, _V, _A, dt, 1.1, 2.0, 0)
    if _LO[j] <= fast[j] <= _HI[j]:
        assert f.code == FaultCode.VELOCITY_JUMP


def test_realtime_drives_keep_setpoints_on_sim_time_through_late_and_missing_commands():
    """Real time: a command arriving late is moved on by its age along its own velocity and
    acceleration, a missing one is extrapolated for up to 3 cycles, then the drive holds. On a
    constant-acceleration trajectory both are exact, so the setpoints are the trajectory itself."""
    from dataclasses import replace

    from sim.config import DriveLimits

    e = CellEmulator(replace(CFG, drive=DriveLimits(max_command_age_steps=3, extrapolate_missing_steps=3)))
    q0 = e.last_output.robot.setpoint_rad.copy()
    acc = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0])  # joint 6 speeding up at 2 rad/s^2
    dt = e.cycle_s

    def at(k):  # the trajectory at step k: position, velocity, acceleration
        return q0 + 0.5 * acc * (k * dt) ** 2, acc * k * dt, acc

    def command(label):  # what a controller answering step `label` sends: the setpoint for label + 1
        q, v, a = at(label + 1)
        return Command(JointCommand(label, q, v, acceleration_radps2=a))

    ages = [0, 1, 1, 2, 0, None, None, 1, 3, None, 0, 0, 0, None, None, None, 1, 0] * 3  # None: nothing arrives
    last = -1
    for age in ages:
        label = None if age is None else e.step_index - age
        if label is not None and label <= last:
            label = None  # a controller never answers a step twice
        o = e.step(command(label) if label is not None else None)
        last = label if label is not None else last
        np.testing.assert_allclose(o.robot.setpoint_rad, at(e.step_index)[0], rtol=0, atol=1e-12)
        assert o.robot.fault.code == FaultCode.NONE
    assert e.n_late_applied >= 9 and e.n_extrapolated >= 15 and o.robot.commands_held == 0

    # Four cycles with nothing, and a command older than the allowed age: the drive holds.
    for _ in range(4):
        o = e.step(None)
    held = o.robot.setpoint_rad.copy()
    assert o.robot.commands_held == 1
    o = e.step(command(e.step_index - 4))
    np.testing.assert_array_equal(o.robot.setpoint_rad, held)
    assert o.robot.commands_held == 2
    # The next command re-engages the drives on the trajectory (the arm stood still meanwhile).
    for _ in range(5):
        o = e.step(command(e.step_index))
    np.testing.assert_allclose(o.robot.setpoint_rad, at(e.step_index)[0], rtol=0, atol=1e-12)
    assert o.robot.fault.code == FaultCode.NONE


def test_a_realtime_drive_fault_says_where_the_setpoint_came_from():
    """A fault in real time names the command (the step it answers and when it came) and how many
    extrapolated setpoints preceded it, so a fault after a stall can be told from a bad command."""
    from dataclasses import replace

    from sim.config import DriveLimits

    e = CellEmulator(replace(CFG, drive=DriveLimits(max_command_age_steps=3, extrapolate_missing_steps=3)))
    q0 = e.last_output.robot.setpoint_rad.copy()
    dt = e.cycle_s
    for _ in range(3):  # a smooth start: the arm holds still
        o = e.step(Command(JointCommand(e.step_index, q0, np.zeros(6))))
    o = e.step(Command(JointCommand(e.step_index, q0, np.zeros(6))))
    # then a velocity step no drive follows in one cycle (5 x the acceleration limit), on a fresh command
    v = np.zeros(6)
    v[5] = 5.0 * e.a_max[5] * dt
    o = e.step(Command(JointCommand(e.step_index, q0 + v * dt, v)))
    assert o.robot.fault.code == FaultCode.VELOCITY_JUMP
    assert f"(command for step {e.step_index - 1} at step {e.step_index - 1})" in o.robot.fault.message
    assert e.n_faults == 1


def test_realtime_drives_that_held_take_no_command_from_before_the_hold():
    """Commands computed before the drives stopped for want of commands cannot know they did: one
    arriving after the hold began (a controller behind, late in transport) would re-engage them
    along the motion they left, and the controller's resume from the hold would then be a jump (a
    `binpick bench faults` run: 6 mrad in joint 2, then a fault in every few steps). From the hold
    on, only a command answering a step of the hold is taken."""
    from dataclasses import replace

    from sim.config import DriveLimits

    e = CellEmulator(replace(CFG, drive=DriveLimits(max_command_age_steps=25, extrapolate_missing_steps=3)))
    q0 = e.last_output.robot.setpoint_rad.copy()
    acc = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0])  # joint 6 speeding up at 2 rad/s^2
    dt = e.cycle_s

    def along(label):  # the setpoint for label + 1 on the trajectory
        t = (label + 1) * dt
        return Command(JointCommand(label, q0 + 0.5 * acc * t * t, acc * t, acceleration_radps2=acc))

    for _ in range(10):
        o = e.step(along(e.step_index))
    sent_before = e.step_index - 1  # the controller's last answer before it fell behind
    for _ in range(6):  # nothing for 6 steps: 3 extrapolated, then the drives hold
        o = e.step(None)
    assert o.robot.holding
    held = o.robot.setpoint_rad.copy()
    o = e.step(along(sent_before + 1))  # answers a step before the hold, 7 late: within the age allowed
    assert o.robot.holding and e.n_stale_after_hold == 1
    np.testing.assert_array_equal(o.robot.setpoint_rad, held)
    # the controller, told of the hold, starts again from it at rest: taken, no fault
    o = e.step(Command(JointCommand(e.step_index - 1, held, np.zeros(6))))
    assert not o.robot.holding and o.robot.fault.code == FaultCode.NONE
    np.testing.assert_array_equal(o.robot.setpoint_rad, held)
