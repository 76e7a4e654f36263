"""Real-time mode keeps pace with the wall clock and counts commands that do not answer the step."""

import time

from sim.commands import Command, JointCommand
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator
from sim.realtime import RealtimeRunner


def test_realtime_paces_by_the_wall_clock_and_holds_stale_commands():
    e = CellEmulator(EmulatorConfig(depth=False, seed=2))
    q = e.last_output.robot.setpoint_rad.copy()
    outs = []
    # A controller that answers every other step only: the others are held and counted.
    source = lambda: Command(JointCommand(e.step_index if e.step_index % 2 == 0 else e.step_index - 1, q))  # noqa: E731
    r = RealtimeRunner(e, source, outs.append)
    t0 = time.perf_counter()
    r.run(0.2)
    stats = r.run(0.2)
    wall = time.perf_counter() - t0
    assert stats.steps == 200 and len(outs) == 200
    assert abs(stats.sim_s - 0.4) < 1e-9
    assert wall >= 0.4 - 0.01  # never faster than the wall clock
    assert outs[-1].robot.commands_held == 100
    assert 0.0 < stats.real_time_factor <= 1.02
