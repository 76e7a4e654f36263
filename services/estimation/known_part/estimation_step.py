"""Another estimation step (Fig. 6): the arm holds its place and the hand joints are excited for a
fixed time, when the transfer ended before the stop rule fired. A primitive like those of
:mod:`services.estimation.primitives` (one cycle per yield)."""
from __future__ import annotations

from collections.abc import Callable, Generator

from services.estimation.controller import Controller
from services.estimation.motion import MotionSample, SinusoidalExcitation
from services.estimation.primitives import move_joints


def excite_in_place(ctl: Controller, excitation: SinusoidalExcitation, duration_s: float,
                    abort: Callable[[], bool] | None = None) -> Generator[None, None, str]:
    """Superpose ``excitation`` (windowed over ``duration_s``, so it starts and ends at rest) on the
    current position; ``abort`` is asked every cycle as in ``move_joints`` ("aborted": the commanded
    state is where the caller continues from)."""
    q0 = ctl.setpoint.position_rad.copy()
    n = max(1, int(round(duration_s / ctl.config.dt_s)))
    for k in range(1, n + 1):
        dq, dqd, dqdd, _ = excitation.sample(k * ctl.config.dt_s, duration_s=duration_s)
        ctl.setpoint = MotionSample(q0 + dq, dqd, dqdd)
        yield
        if ctl.resumed_from_hold:  # the drives stopped the excitation short: back to q0 from their hold
            return (yield from move_joints(ctl, q0))
        if abort is not None and abort():
            return "aborted"
    ctl.setpoint = MotionSample(q0, ctl.setpoint.velocity_rad_s * 0.0, ctl.setpoint.acceleration_rad_s2 * 0.0)
    return "done"
