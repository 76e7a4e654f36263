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


def test_the_emulator_says_when_it_cannot_keep_real_time():
    from sim.realtime import RealtimeStats, SlipWatch

    watch = SlipWatch(min_factor=0.95, every_s=10.0)
    said = []
    for second in range(1, 31):  # 30 s of wall time: real time, then 8 s at a factor of 0.8, then real time
        sim_s = second if second <= 10 else 10 + (min(second, 18) - 10) * 0.8 + max(second - 18, 0)
        said.append((second, watch.update(RealtimeStats(steps=0, late_ticks=second, sim_s=sim_s, wall_s=float(second)))))
    warnings = [(t, w) for t, w in said if w]
    assert [t for t, _ in warnings] == [11]  # once, as it began, not again within 10 s, not after it ended
    assert "real-time factor 0.80" in warnings[0][1] and "1 late ticks" in warnings[0][1]
    assert watch.factor == 1.0
