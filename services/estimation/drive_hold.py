"""Which sensor frames the drives' hold for want of commands applies to (real time).

The drives report in ``robot/state`` when they stopped on their setpoint because no command came
(``holding``), and how late the last command they took arrived (``last_command_age_steps``). They
place every command on their own time by its age (a command k steps late is moved on k steps along
its own velocity and acceleration), so a motion that starts again from the hold must start when the
commands reach them on time: begun while they arrive late (the controller still behind after a
stall), its first commands would be further along, to the drives, than the rest before them (a
velocity step they refuse). So the controller is told the hold for every frame up to its last
report, and after it while the commands arrive more than ``max_lag_steps`` late or the frames lag
the drives' newest report by as much, for at most ``max_wait_steps``."""
from __future__ import annotations

import numpy as np

FRAME_LAG_STEPS = 3  # commands this late, frames this far behind: on time enough to move on
MAX_WAIT_STEPS = 250  # 0.5 s: a controller late for longer moves on all the same
# While the hold applies the controller starts again from its setpoint each frame, so the drives'
# setpoint stays within a few microradians of it; further, something else moved them.
MOVED_OFF_RAD = 1e-4


class DriveHoldReports:
    def __init__(self, max_lag_steps: int = FRAME_LAG_STEPS, max_wait_steps: int = MAX_WAIT_STEPS):
        self.max_lag_steps = max_lag_steps
        self.max_wait_steps = max_wait_steps
        self._newest_step = -1
        self._command_age_steps = 0
        self._hold: tuple[int, np.ndarray] | None = None  # (step, setpoint) of the newest report of a hold

    def on_state(self, step: int, holding: bool, q_setpoint_rad, command_age_steps: int = 0) -> None:
        """Every robot/state (from the sensor reader's thread)."""
        if step >= self._newest_step:
            self._newest_step = step
            self._command_age_steps = command_age_steps
        if holding:
            self._hold = (step, np.asarray(q_setpoint_rad, float))
        elif self._hold is not None and step > self._hold[0] and \
                np.abs(np.asarray(q_setpoint_rad, float) - self._hold[1]).max() > MOVED_OFF_RAD:
            # the drives left the hold's setpoint (a fault, or a command that moved them): starting
            # from it again would be a jump; the fault's recovery starts from where they are
            self._hold = None

    def for_frame(self, frame_step: int) -> tuple[int, np.ndarray] | None:
        """The hold (step, setpoint) the frame of ``frame_step`` is to be answered from, if any."""
        hold = self._hold
        if hold is None:
            return None
        late = max(self._newest_step - frame_step, self._command_age_steps - 1) > self.max_lag_steps
        if hold[0] >= frame_step or (late and frame_step - hold[0] < self.max_wait_steps):
            return hold
        if self._hold is hold:  # on time again past the hold: the motion may go on
            self._hold = None
        return None
