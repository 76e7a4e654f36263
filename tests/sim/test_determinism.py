"""Lockstep: two runs with the same seed and commands give byte-identical outputs."""

import numpy as np

from sim.commands import Command, GripperCommand, JointCommand
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.outputs import StepOutput
from sim.parts import catalogue as cat
from sim.scenes import Q_PARK_RAD, hand_excitation


def _bytes(o: StepOutput) -> bytes:
    parts = [np.int64([o.step, o.stamp_ns]).tobytes()]
    r = o.robot
    parts += [a.tobytes() for a in (r.position_rad, r.velocity_radps, r.effort_nm, r.setpoint_rad)]
    parts.append(f"{r.fault.code}{r.fault.message}{r.commands_received}{r.commands_held}".encode())
    parts += [a.tobytes() for a in (o.jr3_force_n, o.jr3_torque_nm, o.jr3_accel_mps2, o.jr3_angaccel_radps2,
                                     o.imu_gyro_radps, o.imu_accel_mps2)]
    parts.append(f"{o.gripper.phase}{o.gripper.width_m!r}".encode())
    if o.depth is not None:
        parts.append(o.depth.depth_mm.tobytes())
    t = o.truth
    parts += [t.X_WO[k].tobytes() for k in sorted(t.X_WO)]
    parts.append(t.grasped.encode())
    return b"".join(parts)


def _run(seed: int) -> list[bytes]:
    rng = np.random.default_rng(0)
    parts = []
    for i in range(3):
        X = np.eye(4)
        X[:3, 3] = [0.3 + 0.06 * i, 0.0, 0.12]
        parts.append(cat.toy(f"toy{i}", rng, wooden=i % 2 == 0).with_pose(X))
    e = CellEmulator(EmulatorConfig(seed=seed), parts=tuple(parts), q_init_rad=np.array(Q_PARK_RAD))
    q0 = e.last_output.robot.setpoint_rad.copy()
    out = [_bytes(e.last_output)]
    for n in range(60):
        q, qd = hand_excitation(q0, (n + 1) * e.cycle_s)
        g = GripperCommand(close=True) if n == 10 else None
        cmd = None if n == 30 else Command(JointCommand(e.step_index, q, qd), g)  # one missing command
        out.append(_bytes(e.step(cmd)))
    e.close()
    return out


def test_lockstep_runs_repeat_byte_for_byte():
    a, b = _run(11), _run(11)
    assert len(a) == len(b) == 61
    assert all(x == y for x, y in zip(a, b))
    c = _run(12)
    assert any(x != y for x, y in zip(a, c))  # another seed: other noise
