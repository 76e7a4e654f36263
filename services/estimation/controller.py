"""The 2 ms control loop's brain: runs a robot program against the stream of sensor frames.

A program is a generator: each ``yield`` ends one control cycle, after the program (through the
manipulation primitives in :mod:`services.estimation.primitives`) has set this cycle's setpoint.
Sequential robot logic then reads as a sequence, and a new target set inside a cycle is commanded
in that same cycle. Pure: no transport, no wall clock; time is the frames' sim time.
"""
from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np

from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.motion import JointLimits, JointMotion, MotionSample
from services.estimation.sensor_frame import SensorFrame
from services.estimation.setpoint import ControlOutput, CycleEventOut, GraspPoseOut, InertialEstimateOut, VisionRequestOut
from services.estimation.view import CameraView
from services.estimation.vision_link import VisionLink, VisionPose

# Steps caught up after a stall, at most (100 ms); past that the trajectory falls behind sim time.
_MAX_CATCH_UP_CYCLES = 50
# After a recovery the commands ask the drives to leave their fault for this many steps: the
# drives apply a command up to 25 steps late, so one of them lands even through a stall.
RESET_FAULT_STEPS = 25
# Drive reports of a hold within this many steps of the last one are the same hold (counted once).
HOLD_REPORT_LAG_STEPS = 10

Program = Callable[["Controller"], Generator[None, None, str | None]]


# the attempt-end detail after a drive fault (evaluators tell such an attempt by it)
DRIVE_FAULT_DETAIL = "failed: drive fault"

class Controller:
    def __init__(self, arm: ArmModel, config: ControllerConfig, program: Program, lockstep: bool = True):
        self.arm = arm
        self.config = config
        self.limits = JointLimits.of(arm.plan_params, config.limit_scale)  # the soft limits
        self.view = CameraView(arm)
        self.lockstep = lockstep
        self.vision = self._new_vision_link()
        self._vision_request: VisionRequestOut | None = None  # the last request sent, to ask again
        self._program_factory = program
        self._program: Generator | None = None
        self.frame: SensorFrame | None = None
        self.motion: JointMotion | None = None
        self.setpoint: MotionSample | None = None
        self.contact_X_WG: np.ndarray | None = None  # commanded gripper pose when the last guarded move (primitives.move_linear) felt its contact
        self._out: ControlOutput | None = None
        self.finished = False
        self.finish_reason = ""
        self.counters: dict[str, int] = {}
        self._last_step: int | None = None
        self._fault: tuple[int, str, np.ndarray | None] | None = None  # a refusal the drives reported, not yet recovered from
        self._recovered_at_step = -1
        self._reset_until_step = -1  # commands up to this step ask the drives to leave their fault
        self._attempt_open = False
        # failed attempts since the last placed part, across program restarts: a drive fault restarts
        # the program (and its own count) but counts towards the end of the run like a failed attempt
        self.failed_in_row = 0
        self.held_X_GO: np.ndarray | None = None  # the held part's estimated pose in G, for the view (binpick.viz)
        self._sensor_restart: tuple[np.ndarray | None] | None = None  # the sensors started over, not yet resumed from
        self._drives_holding: tuple[int, np.ndarray] | None = None  # (step, setpoint) the drives stopped on, not yet resumed from
        self._resumed_at_step = -1
        # True for the cycle in which the program resumes from the drives' hold: the motion
        # primitives then plan the rest of their motion again from the setpoint, at rest
        self.resumed_from_hold = False

    # ---- the loop -------------------------------------------------------------------------------
    def on_frame(self, frame: SensorFrame) -> ControlOutput:
        """Answer one step's sensor frame with the setpoints for the next step.

        In real time a frame can come several steps after the last one answered (the machine was
        busy; the stale frames were skipped). The program then runs one cycle per elapsed step, on
        the newest frame, so the trajectory stays on sim time: setpoints that lagged behind it would
        look to the drives like a velocity jump. In lockstep every step is answered (one cycle)."""
        if self._sensor_restart is not None:
            self._last_step = None  # steps count from the new emulator's 0: no catch-up across the restart
        cycles = 1
        if not self.lockstep and self._last_step is not None:
            cycles = min(max(frame.step - self._last_step, 1), _MAX_CATCH_UP_CYCLES)
            if cycles > 1:
                self.count("catch_up_cycles", cycles - 1)
        self._last_step = frame.step
        self.frame = frame
        if self.motion is None:
            self._start_program(frame)
        out = self._out = ControlOutput(frame.step, self.setpoint.position_rad, self.setpoint.velocity_rad_s,
                                        self.setpoint.acceleration_rad_s2)
        if self._sensor_restart is not None:
            self._resume_after_restart(frame)
        elif self._fault is not None:
            self._recover(frame)
        elif self._drives_holding is not None:
            self._resume_after_hold(frame)
            cycles = 1  # the trajectory starts again from the hold: nothing to catch up with
        # Lockstep has no fault feedback (a lockstep cell never stalls; the controller does not
        # read robot/state there), so each command asks to go on from a refusal, as the one
        # answering the next step; in real time only the commands after a recovery ask.
        out.reset_fault = self.lockstep or frame.step <= self._reset_until_step
        for _ in range(cycles):
            if self.finished:
                break
            try:
                next(self._program)
            except StopIteration as stop:
                self._finish(stop.value or "program ended")
        self.resumed_from_hold = False
        sp = self.setpoint
        out.position_rad, out.velocity_rad_s, out.acceleration_rad_s2 = sp.position_rad, sp.velocity_rad_s, sp.acceleration_rad_s2
        out.finished = self.finished
        self._out = None
        return out

    def on_drive_fault(self, fault_step: int, message: str, q_held_rad: np.ndarray | None = None) -> None:
        """The drives refused a setpoint (robot/state) and hold ``q_held_rad``, the setpoint they
        report. In real time a stall can leave the drives holding while the trajectory went on;
        recovered from in the next cycle. Faults from before the last recovery (still in flight)
        are ignored."""
        if fault_step > self._recovered_at_step and self._fault is None:
            held = None if q_held_rad is None or len(q_held_rad) != 6 else np.asarray(q_held_rad, float).copy()
            self._fault = (fault_step, message, held)
        elif fault_step <= self._recovered_at_step and self._last_step is not None and self._last_step > self._reset_until_step:
            # the drives still hold the fault recovered from: none of the asking commands reached them in time
            self._reset_until_step = self._last_step + RESET_FAULT_STEPS

    def on_drives_holding(self, state_step: int, q_held_rad: np.ndarray) -> None:
        """Real time: the drives report that they stopped on ``q_held_rad`` for want of commands
        (this controller answered no step for longer than they extrapolate its last command: a
        stalled CPU). No fault: the program goes on from there in the next cycle, the motion under
        way planned again from rest, where a command further along the trajectory would be a jump
        the drives refuse. Told for every frame the hold applies to
        (:class:`services.estimation.drive_hold.DriveHoldReports`), each starting the motion
        afresh from there."""
        q = np.asarray(q_held_rad, float)
        if (self._last_step is not None  # before its first command the drives hold as they should
                and self._fault is None and self._sensor_restart is None and q.shape == (6,)):
            self._drives_holding = (state_step, q.copy())

    def _resume_after_hold(self, frame: SensorFrame) -> None:
        state_step, q_held = self._drives_holding
        self._drives_holding = None
        if state_step > self._resumed_at_step + HOLD_REPORT_LAG_STEPS:  # a new hold, not this one's next report
            self.count("resumed_from_drive_hold")
            self.event("run", "instant", f"the drives held at step {state_step} for want of commands: "
                       "the motion resumed from their setpoint")
        self._resumed_at_step = max(self._resumed_at_step, state_step)
        self.setpoint = MotionSample(q_held, np.zeros(6), np.zeros(6))
        self.resumed_from_hold = True

    def _recover(self, frame: SensorFrame) -> None:
        """Stop the program, plan again from the setpoint the drives hold, start the program afresh.

        Not from the encoders: an arm stopped mid-motion still settles onto the held setpoint
        (servo lag, a few hundredths of a radian at speed), and a first setpoint that far from it
        is a jump the drives refuse again."""
        fault_step, message, q_held = self._fault
        self._fault = None
        self._recovered_at_step = max(frame.step, fault_step)  # robot/state can run ahead of the frames answered
        self._reset_until_step = frame.step + RESET_FAULT_STEPS
        self.count("drive_fault_recoveries")
        if self._attempt_open:
            self.event("attempt", "end", DRIVE_FAULT_DETAIL)
        else:
            self.failed_in_row += 1  # between attempts (a push, a move to the drop pose): failed work all the same
        if self._program is not None:
            self._program.close()
        if self.failed_in_row >= self.config.max_consecutive_failures:
            self.event("run", "instant", f"drive fault at step {fault_step} ({message})")
            self._finish(f"stopped after {self.failed_in_row} failed attempts in a row (the last a drive fault)")
            self._hold_at(q_held if q_held is not None else frame.q_rad)
            return
        self.event("run", "instant", f"drive fault at step {fault_step} ({message}): program restarted from the setpoint the drives hold")
        self._start_program(frame, q_held)

    def on_sensor_restart(self, q_held_rad: np.ndarray | None = None) -> None:
        """The sensor streams started over (a restarted emulator: its steps count from 0 again, its
        drives hold ``q_held_rad``, from its robot/state, if known). Resumed from in the next cycle."""
        held = None if q_held_rad is None or len(q_held_rad) != 6 else np.asarray(q_held_rad, float).copy()
        self._sensor_restart = (held,)

    def _resume_after_restart(self, frame: SensorFrame) -> None:
        """The arm is read again and the program starts afresh from where the new drives hold (the
        encoders of an arm at rest when they did not say); the old emulator's faults are forgotten."""
        (q_held,) = self._sensor_restart
        self._sensor_restart = None
        self._fault = None
        self._recovered_at_step = -1  # the new emulator's fault steps start from 0
        self.count("sensor_restarts")
        if self._attempt_open:
            self.event("attempt", "end", "failed: the emulator restarted")
        self.event("run", "instant", f"the sensor streams started over at step {frame.step}: program restarted from "
                   + ("the setpoint the drives hold" if q_held is not None else "the encoders"))
        if self._program is not None:
            self._program.close()
        self._start_program(frame, q_held)

    def _new_vision_link(self) -> VisionLink:
        c = self.config
        return VisionLink(self.lockstep, c.vision_frames, c.vision_latency_ms, c.vision_timeout_s)

    def _start_program(self, frame: SensorFrame, q_start_rad: np.ndarray | None = None) -> None:
        """A new program run from the arm at rest at ``q_start_rad`` (default: where the frame's
        encoders have it; the first frame, or after a fault the drives did not say where they hold)."""
        self._hold_at(frame.q_rad if q_start_rad is None else q_start_rad)
        self.vision = self._new_vision_link()
        self._program = self._program_factory(self)

    def _hold_at(self, q_rad: np.ndarray) -> None:
        q = np.asarray(q_rad, float).copy()
        self.motion = JointMotion(q, self.limits, self.config.dt_s)
        self.setpoint = MotionSample(q, np.zeros_like(q), np.zeros_like(q))

    def _finish(self, reason: str) -> None:
        self.finished = True
        self.finish_reason = reason
        self.event("run", "end", reason)

    def deliver_vision(self, reply: VisionPose) -> None:
        if not self.vision.deliver(reply, self.frame.stamp_ns if self.frame else 0):
            self.count("vision_replies_ignored")

    def vision_deadline_ns(self) -> int | None:
        return self.vision.deadline_ns

    # ---- what programs and primitives use -------------------------------------------------------
    @property
    def now_ns(self) -> int:
        return self.frame.stamp_ns

    def event(self, phase: str, edge: str, detail: str = "", dead_time_s: float = 0.0) -> None:
        if phase == "attempt" and edge in ("start", "end"):
            self._attempt_open = edge == "start"
            if edge == "end":
                self.failed_in_row = 0 if detail.startswith("placed") else self.failed_in_row + 1
        self._out.events.append(CycleEventOut(phase, edge, detail, dead_time_s))

    def command_gripper(self, action: str) -> None:
        self._out.gripper = action
        if action == "open":
            self.held_X_GO = None

    def estimate_held_part(self, X_GO: np.ndarray) -> None:
        """What the program believes of the part in the jaws: its frame O in G (for the view only)."""
        self.held_X_GO = np.asarray(X_GO, dtype=float).copy()

    def request_vision(self, grasp_type: str, exclude_p_W: list[np.ndarray] | None = None, exclude_radius_m: float = 0.0,
                       frames_after_ns: int | None = None) -> None:
        """Ask vision for a pose from the first n frames taken from now on, or from ``frames_after_ns``
        on: a program that knows the arm has stayed out of the camera's view since then (asking again
        after a reply without a pose, say) lets vision use frames it already holds."""
        frames_from_ns = None if frames_after_ns is None else min(int(frames_after_ns), self.now_ns)
        self._send_vision_request(VisionRequestOut(grasp_type, self.now_ns, list(exclude_p_W or []), exclude_radius_m, frames_from_ns))

    def ask_vision_again(self) -> None:
        """The outstanding request once more, for the same frames (it timed out: vision may have
        restarted and lost it, or be starved of CPU and still computing it, whose reply is taken too)."""
        last = self._vision_request
        if last is None or self.vision.pending_stamp_ns is None:
            raise RuntimeError("no vision request to ask again")
        self._send_vision_request(VisionRequestOut(last.grasp_type, self.now_ns, list(last.exclude_p_W), last.exclude_radius_m,
                                                   self.vision.pending_frames_from_ns), again=True)

    def _send_vision_request(self, request: VisionRequestOut, again: bool = False) -> None:
        self._out.vision_request = self._vision_request = request
        self.vision.requested(request.stamp_ns, request.min_frame_stamp_ns, again)
        self.count("vision_requests")

    def publish_inertial(self, estimate: InertialEstimateOut) -> None:
        self._out.inertial = estimate

    def publish_grasp_pose(self, grasp_pose: GraspPoseOut) -> None:
        self._out.grasp_pose = grasp_pose
        if grasp_pose.chosen >= 0:
            self.estimate_held_part(grasp_pose.hypotheses[grasp_pose.chosen].X_GO)

    def publish_place_pose(self, X_WG: np.ndarray) -> None:
        self._out.place_pose_W = X_WG

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + n
