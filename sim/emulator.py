"""The emulator core: the work cell stepped one 2 ms control cycle at a time, free of any transport.

``CellEmulator.step(command)`` applies the command for the cycle, runs the physics substeps and
returns a :class:`sim.outputs.StepOutput` with every sensor sample of the new step (same stamp and
step index) and the ground truth. Sensors sample the state at the start of the cycle's last physics
substep (all from the same MuJoCo forward pass, so they are mutually consistent); at 4 substeps
that is a 0.5 ms sensor latency.

Step numbering: after construction the emulator is at step 0 (``last_output``). A joint command
answers the step it names: the command that arrives for step n -> n+1 must name n. A command that
names another step is late; it and a missing command hold the last setpoint and are counted.
"""

from __future__ import annotations

import time
from dataclasses import replace

import mujoco
import numpy as np

from binpick.cell.cell import CellDescription, load_cell
from binpick.dynamics.load_model import phi_from_body, transform_phi
from binpick.geometry.transforms import inv_X
from binpick.robot.parameters import RX60, ArmParameters
from sim.calibration import TrueCell, perturb_cell
from sim.commands import NO_FAULT, Command, Fault, FaultCode, check_setpoint
from sim.config import EmulatorConfig
from sim.depth import DepthCamera, DepthWorker, frame_step
from sim.depth_process import DepthProcess
from sim.errors import SimError
from sim.feeder_shuttle import FeederShuttle
from sim.mjcf.builder import CellModelSpec, build_mjcf
from sim.outputs import DepthFrame, GripperSample, RobotStateSample, StepOutput, Truth
from sim.parts.spec import PartSpec
from sim.pneumatics import PneumaticDrive
from sim.sensors.adis import AdisModel
from sim.sensors.encoders import Encoders, JawSensor
from sim.sensors.jr3 import Jr3Model

G_W = np.array([0.0, 0.0, -9.81])
# A command placed more than this many steps on by its age is the drive's extrapolation as much as
# its own are (along the command's velocity and acceleration, the trajectory's jerk unknown to it):
# the command after it is checked for velocity alone, as after those. At 3 steps the jerk's share
# is below a tenth of the acceleration check's margin; at 10 (a 20 ms cycle) it is all of it.
_PLACED_AHEAD_RESYNC_STEPS = 3
_JAW_SPEED_STOPPED_MPS = 0.002


def _X(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    X = np.empty((4, 4))
    X[:3, :3] = np.asarray(mat).reshape(3, 3)
    X[:3, 3] = pos
    X[3] = (0.0, 0.0, 0.0, 1.0)
    return X


def _X_many(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    """(n, 4, 4) poses from (n, 3) positions and (n, 9) row-major rotations, in one go."""
    X = np.zeros((len(pos), 4, 4))
    X[:, :3, :3] = mat.reshape(-1, 3, 3)
    X[:, :3, 3] = pos
    X[:, 3, 3] = 1.0
    return X


class CellEmulator:
    """MuJoCo work cell: arm with flexible joints and servos, JR3, ADIS, pneumatic gripper, Kinect.

    Args:
        config: physics, noise and calibration-error settings (seeded by ``config.seed``).
        parts: parts in the scene at their initial poses (e.g. a settled pile).
        cell: nominal cell description (default config/cell.json); the truth is perturbed from it.
        arm: arm parameters (default the RX60-sized arm).
        q_init_rad: initial joint angles (default arm.q_home_rad).
        gripper_closed: start with the gripper closed.
        depth: "sync" (frames rendered inside step, in StepOutput.depth), "async" (rendered in a
            thread from a snapshot of the frame's step and handed to ``depth_sink``; for real-time
            mode, the frames are the same as in sync mode), "process" (the same, rendered in a child
            process so rendering does not share the physics loop's GIL), or "off".
        depth_sink: receives each DepthFrame in "async"/"process" mode (called from a worker thread).
        depth_block: in "async"/"process" mode, wait for the renderer instead of dropping a frame when
            it is 4 frames behind (no frame is lost; stepping slows down instead).
        initial_gap_m: initial inner jaw gap (m), e.g. a part's width for a test grasp.
        feeder_dwell_s: the feeder's shuttle takes a part that has rested on it this long
            (:mod:`sim.feeder_shuttle`; for runs that place part after part); None: the feeder keeps
            what is placed on it.
    """

    def __init__(
        self,
        config: EmulatorConfig = EmulatorConfig(),
        parts: tuple[PartSpec, ...] = (),
        cell: CellDescription | None = None,
        arm: ArmParameters = RX60,
        q_init_rad: np.ndarray | None = None,
        gripper_closed: bool = False,
        depth: str = "sync",
        initial_gap_m: float | None = None,
        depth_sink=None,
        depth_block: bool = False,
        feeder_dwell_s: float | None = None,
    ):
        self.config = config
        self.cell = cell if cell is not None else load_cell()
        self.arm = arm
        self.parts = tuple(parts)
        seed = config.seed
        rng_cal = None if config.perfect_calibration else np.random.default_rng([seed, 1])
        self.truth_cell: TrueCell = perturb_cell(self.cell, config.calibration, rng_cal, arm, config.jr3, config.adis,
                                                 config.kinect, config.jaw_sensor)
        xml, assets = build_mjcf(CellModelSpec(self.cell, self.truth_cell, arm, config.physics, self.parts))
        self.mjcf = xml
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        m = self.model
        phys = config.physics
        self.cycle_s = phys.cycle_s
        self.substeps = phys.substeps
        self.steps_per_s = int(round(1.0 / phys.cycle_s))
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i + 1}") for i in range(6)]
        self.qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self.dadr = np.array([m.jnt_dofadr[j] for j in jid])
        if phys.flexible_joints:
            fid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i + 1}_flex") for i in range(6)]
            self.flex_jid = np.array(fid)
            self.flex_qadr = np.array([m.jnt_qposadr[j] for j in fid])
            self.flex_dadr = np.array([m.jnt_dofadr[j] for j in fid])
        else:
            self.flex_jid = self.flex_qadr = self.flex_dadr = np.zeros(0, dtype=int)
        self.jaw_qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                                  for n in ("jaw_a", "jaw_b")])
        self.jaw_dadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                                  for n in ("jaw_a", "jaw_b")])
        self.jaw_body = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("jaw_a", "jaw_b")}
        self.jaw_a_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "jaw_a")
        self.jaw_b_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "jaw_b")
        self.tool_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "jr3_tool")
        self.site_S = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "jr3_S")
        self.site_I = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "adis_I")
        self.site_G = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp_G")
        self.part_body = {p.name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, p.name) for p in self.parts}
        self.part_kind = {p.name: p.kind for p in self.parts}
        self.body_part = {b: n for n, b in self.part_body.items()}
        self._sens = {n: slice(m.sensor_adr[i], m.sensor_adr[i] + m.sensor_dim[i])
                      for i, n in ((i, m.sensor(i).name) for i in range(m.nsensor))}

        q0 = np.array(arm.q_home_rad if q_init_rad is None else q_init_rad, dtype=float)
        geo = self.cell.gripper.geometry
        self.jaw_stroke_m = 0.5 * (geo.gap_max_m - geo.gap_min_m)
        self._set_initial_state(q0, gripper_closed, initial_gap_m)
        self._tune_drives()
        self._settle_flex()

        self.lower, self.upper = arm.lower, arm.upper
        self.v_max = np.array(arm.velocity_limit_rad_s)
        self.a_max = np.array(arm.acceleration_limit_rad_s2)
        self.q_sp = q0.copy()  # last accepted setpoint
        self.qd_sp = np.zeros(6)
        self.v_last = np.zeros(6)
        self._last_accepted_step = -1  # the step the last accepted command answered
        self.n_late_applied = 0
        self.n_extrapolated = 0
        self._a_sp = np.zeros(6)  # acceleration feed-forward of the last applied command
        self._extrapolate_left = 0
        self._resync = False
        self._holding = False  # real time: stopped on q_sp for want of a command, not by a fault
        self._held_since_step = 0  # the first step of the current hold
        self.n_stale_after_hold = 0  # commands refused as answering a step before the hold began
        self._last_command_age = 0  # real time: steps between the step a command answered and its arrival
        self.fault: Fault = NO_FAULT
        self.n_received = self.n_held = self.n_refused = 0
        self.n_faults = 0  # drive faults raised (a fault held over several refused commands counts once)
        g = self.cell.gripper
        self.pneumatic = PneumaticDrive(g.valve_delay_s, g.pressure_time_constant_s, g.grip_force_n,
                                        closed=gripper_closed)
        # the sensors as emulated (noise levels within the truth's spread of the datasheet values)
        self.jr3 = Jr3Model(self.truth_cell.jr3, np.random.default_rng([seed, 2]))
        self.adis = AdisModel(self.truth_cell.adis, np.random.default_rng([seed, 3]))
        self.encoders = Encoders(config.encoders.counts_per_rev)
        self.jaw_sensor = JawSensor(self.truth_cell.jaw_sensor, np.random.default_rng([seed, 4]))
        self.step_index = 0
        self._next_frame = 0
        self._enc_idx: np.ndarray | None = None
        self._depth: DepthCamera | None = None
        self._depth_worker: DepthWorker | DepthProcess | None = None
        self.kinect_seed = kinect_seed = seed * 7919 + 11
        if config.depth and depth == "sync":
            self._depth = self.new_depth_camera()
        elif config.depth and depth in ("async", "process"):
            if depth_sink is None:
                raise SimError(f"depth={depth!r} needs a depth_sink")
            worker = DepthWorker if depth == "async" else DepthProcess
            self._depth_worker = worker(m, self.truth_cell.camera, kinect_seed, self.cell.camera_zfar_m, depth_sink,
                                        block_when_full=depth_block, params=self.truth_cell.kinect)
        elif depth not in ("sync", "async", "process", "off"):
            raise SimError(f"depth must be 'sync', 'async', 'process' or 'off', not {depth!r}")
        self.shuttle = (None if feeder_dwell_s is None else
                        FeederShuttle(m, (self.truth_cell.cell or self.cell).feeder, self.part_body, lambda: set(self._jaw_contacts()),
                                      feeder_dwell_s, self.cycle_s))
        self.physics_s = 0.0
        self._part_body_ids = np.array(list(self.part_body.values()), dtype=int)
        self._phi_g_key: bytes | None = None
        self._phi_g = np.zeros(10)
        mujoco.mj_forward(m, self.data)
        self._qpos_sampled = self.data.qpos.copy()
        self._enc_last = self.encoders.position_rad(self.data.sensordata[self._enc_slice()])
        self.last_output = self._output()

    # ------------------------------------------------------------------ set-up
    def new_depth_camera(self) -> DepthCamera:
        """A renderer of this cell's Kinect as emulated: the true intrinsics and the truth's depth
        model (for callers that render frames themselves, e.g. the in-process cell)."""
        return DepthCamera(self.model, self.truth_cell.camera, self.kinect_seed, self.cell.camera_zfar_m,
                           params=self.truth_cell.kinect)

    def _enc_slice(self) -> np.ndarray:
        if self._enc_idx is None:
            self._enc_idx = self._enc_slice_uncached()
        return self._enc_idx

    def _enc_slice_uncached(self) -> np.ndarray:
        return np.concatenate([np.arange(self._sens[f"enc{i + 1}"].start, self._sens[f"enc{i + 1}"].stop)
                               for i in range(6)])

    def _set_initial_state(self, q0: np.ndarray, gripper_closed: bool, gap_m: float | None) -> None:
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self.qadr] = q0
        d.qpos[self.jaw_qadr] = 0.0 if gripper_closed else self.jaw_stroke_m
        if gap_m is not None:
            geo = self.cell.gripper.geometry
            d.qpos[self.jaw_qadr] = np.clip(0.5 * (gap_m - geo.gap_min_m), 0.0, self.jaw_stroke_m)
        mujoco.mj_forward(self.model, d)

    def _tune_drives(self) -> None:
        """Servo gains from the arm's inertia at q_home, jaws open; joint stiffness the arm's nominal
        times the truth's calibration error, damping for the configured ratio at that inertia.

        A fixed reference pose, so every scenario (and start pose) gets the same drives and structure.
        """
        m, d, phys = self.model, self.data, self.config.physics
        if phys.flexible_joints and not self.arm.joint_stiffness_nm_per_rad:
            raise SimError(f"flexible joints need the arm's joint stiffness; {self.arm.name!r} has none")
        qpos = d.qpos.copy()
        d.qpos[self.qadr] = self.arm.q_home_rad
        d.qpos[self.flex_qadr] = 0.0
        d.qpos[self.jaw_qadr] = self.jaw_stroke_m
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        self.kp = np.zeros(6)
        self.kv = np.zeros(6)
        for i in range(6):
            J = M[self.dadr[i], self.dadr[i]]
            w = 2.0 * np.pi * phys.servo_bandwidth_hz[i]
            self.kp[i] = J * w * w
            self.kv[i] = 2.0 * phys.servo_damping_ratio * J * w
            m.actuator_gainprm[i, 0] = self.kp[i]
            m.actuator_biasprm[i, 1] = -self.kp[i]
            m.actuator_biasprm[i, 2] = -self.kv[i]
            if phys.flexible_joints:
                I_link = M[self.flex_dadr[i], self.flex_dadr[i]]
                k = self.arm.joint_stiffness_nm_per_rad[i] * self.truth_cell.joint_stiffness_scale[i]
                m.jnt_stiffness[self.flex_jid[i]] = k
                m.dof_damping[self.flex_dadr[i]] = 2.0 * phys.joint_damping_ratio * np.sqrt(k * I_link)
        self.joint_stiffness_nm_per_rad = m.jnt_stiffness[self.flex_jid].copy() if phys.flexible_joints else None

    def _settle_flex(self) -> None:
        """Start with the structure deflected by gravity (static equilibrium), not bouncing."""
        if not self.config.physics.flexible_joints:
            return
        m, d = self.model, self.data
        k = m.jnt_stiffness[self.flex_jid]
        for _ in range(6):
            mujoco.mj_forward(m, d)
            d.qpos[self.flex_qadr] = -d.qfrc_bias[self.flex_dadr] / k
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------------ stepping
    @property
    def stamp_ns(self) -> int:
        return self.step_index * int(round(self.cycle_s * 1e9))

    def _accept_joint_command(self, command: Command | None) -> None:
        if self.config.drive.max_command_age_steps > 0:
            self._accept_realtime(command.joints if command is not None else None)
            return
        jc = command.joints if command is not None else None
        if jc is None:
            self.n_held += 1
            self._hold()
            return
        self.n_received += 1
        age = self.step_index - jc.step
        if age < 0 or age > self.config.drive.max_command_age_steps or jc.step <= self._last_accepted_step:
            self.n_held += 1
            self._hold()
            return
        if self.fault.code != FaultCode.NONE and not jc.reset_fault:
            self.n_refused += 1
            self._hold()
            return
        # Time between setpoints on the controller's own clock (the steps the commands answer): a
        # late command is one cycle of the controller's trajectory, however late it came.
        gap = jc.step - self._last_accepted_step
        dt = self.cycle_s * gap
        fault = check_setpoint(
            jc.position_rad, jc.velocity_radps, self.q_sp, self.v_last, self.lower, self.upper,
            self.v_max, self.a_max, dt, self.config.drive.velocity_margin,
            self.config.drive.acceleration_margin, self.step_index,
        )
        if fault.code != FaultCode.NONE:
            self.n_faults += self.fault.code == FaultCode.NONE
            self.fault = fault
            self.n_refused += 1
            self.v_last = np.zeros(6)
            self._hold()
            return
        self.fault = NO_FAULT
        if age > 0:
            self.n_late_applied += 1
        q_new = np.asarray(jc.position_rad, dtype=float)
        # after a gap the mean velocity over it is not the trajectory's: take the feed-forward
        self.v_last = (q_new - self.q_sp) / dt if gap == 1 or jc.velocity_radps is None else np.asarray(jc.velocity_radps, dtype=float)
        self._last_accepted_step = jc.step
        self.q_prev_sp = self.q_sp
        self.q_sp = q_new.copy()
        self.qd_sp = np.zeros(6) if jc.velocity_radps is None else np.asarray(jc.velocity_radps, dtype=float)

    def _accept_realtime(self, jc) -> None:
        """Real time: setpoints on sim time, whatever the jitter of the commands' arrival.

        A command answering step L arrives at step n (age n - L, up to max_command_age_steps); it
        was computed for step L + 1, so it is moved on by its age along its own velocity and
        acceleration. When none arrives, the drive goes on along the last command for up to
        extrapolate_missing_steps cycles, then holds. Every setpoint is checked one cycle after the
        one before it (the drives' own clock)."""
        drive, dt = self.config.drive, self.cycle_s
        fresh = jc is not None and 0 <= self.step_index - jc.step <= drive.max_command_age_steps \
            and jc.step > self._last_accepted_step
        if fresh and self._holding and jc.step < self._held_since_step:
            # answers a step before the drives stopped: computed along the motion they left, it
            # cannot know they did (seen: two commands delayed 30 ms in transport re-engaged the
            # drives 6 mrad further along, and the controller's resume from the hold was then a jump)
            fresh = False
            self.n_stale_after_hold += 1
        if jc is not None:
            self.n_received += 1
        extrapolated_before = drive.extrapolate_missing_steps - self._extrapolate_left
        if fresh:
            if self.fault.code != FaultCode.NONE and not jc.reset_fault:
                self.n_refused += 1
                self._hold()
                return
            age_s = (self.step_index - jc.step) * dt
            v = np.zeros(6) if jc.velocity_radps is None else np.asarray(jc.velocity_radps, dtype=float)
            a = np.zeros(6) if jc.acceleration_radps2 is None else np.asarray(jc.acceleration_radps2, dtype=float)
            if v.shape != (6,) or a.shape != (6,):
                v, a = np.full(6, np.nan), np.zeros(6)  # refused as malformed below
            has_velocity = jc.velocity_radps is not None
            q_new = np.asarray(jc.position_rad, dtype=float) + v * age_s + 0.5 * a * age_s**2
            v_new, a_new = v + a * age_s, a
            self._last_accepted_step = jc.step
            self._last_command_age = self.step_index - jc.step
            placed_ahead = self._last_command_age > _PLACED_AHEAD_RESYNC_STEPS
            if self.step_index > jc.step:
                self.n_late_applied += 1
            self._extrapolate_left = drive.extrapolate_missing_steps
        elif self._extrapolate_left > 0 and self.fault.code == FaultCode.NONE:
            self._extrapolate_left -= 1
            self.n_extrapolated += 1
            q_new = self.q_sp + self.qd_sp * dt + 0.5 * self._a_sp * dt**2
            v_new, a_new = self.qd_sp + self._a_sp * dt, self._a_sp
            has_velocity = True
            placed_ahead = True
        else:
            self.n_held += 1
            self._hold()
            self.v_last = np.zeros(6)
            self._a_sp = np.zeros(6)
            self._resync = True
            if not self._holding:
                self._held_since_step = self.step_index
            self._holding = True
            return
        # After a hold the arm stopped while the controller's trajectory went on: the first command
        # re-engages with the velocity check alone (a jump no drive could follow is still refused).
        a_margin = np.inf if self._resync else drive.acceleration_margin
        fault = check_setpoint(q_new, v_new, self.q_sp, self.v_last, self.lower, self.upper, self.v_max, self.a_max,
                               dt, drive.velocity_margin, a_margin, self.step_index)
        if fault.code != FaultCode.NONE:
            # where the setpoint came from, for whoever reads the fault: a late command moved on by its
            # age, or the drive's own extrapolation, and what came before it
            origin = (f"command for step {jc.step} at step {self.step_index}" if fresh
                      else "extrapolated setpoint") + (f", after {extrapolated_before} extrapolated" if extrapolated_before else "")
            fault = replace(fault, message=f"{fault.message} ({origin})")
            self.n_faults += self.fault.code == FaultCode.NONE
            self.fault = fault
            self.n_refused += 1
            self.v_last = np.zeros(6)
            self._a_sp = np.zeros(6)
            self._extrapolate_left = 0
            self._resync = True
            self._hold()
            return
        # After an extrapolated setpoint (the drive's own, or a late command placed far on by its age)
        # the next command corrects what the extrapolation missed (the trajectory's jerk): a small
        # step the drive follows, which the one-cycle acceleration check would take for a jump; so it
        # too is checked for velocity alone.
        self._resync = placed_ahead
        self._holding = False
        self.fault = NO_FAULT
        # the velocity the next setpoint is checked against: the commanded one (a re-engaging jump's
        # finite difference is no velocity the trajectory goes on with)
        self.v_last = v_new if has_velocity else (q_new - self.q_sp) / dt
        self.q_prev_sp = self.q_sp
        self.q_sp = q_new
        self.qd_sp = v_new
        self._a_sp = a_new

    def _hold(self) -> None:
        self.q_prev_sp = self.q_sp
        self.qd_sp = np.zeros(6)

    def step(self, command: Command | None = None) -> StepOutput:
        """Advance one control cycle with this command (None = nothing arrived) and return its output."""
        t0 = time.perf_counter()
        m, d = self.model, self.data
        self._accept_joint_command(command)
        if self.shuttle is not None:
            self.shuttle.step(d, self.step_index)
        if command is not None and command.gripper is not None:
            self.pneumatic.command(command.gripper.close, d.time)
        # Noslip (no creep of a held part) costs half the step in a full bin: only while holding.
        m.opt.noslip_iterations = self.config.physics.noslip_iterations if self._jaws_touch_part() else 0
        dt = m.opt.timestep
        K = self.substeps
        ff = self.kv / self.kp
        for k in range(K):
            frac = (k + 1) / K
            q_t = self.q_prev_sp + frac * (self.q_sp - self.q_prev_sp)
            d.ctrl[:6] = q_t + ff * self.qd_sp
            force = self.pneumatic.advance(d.time, dt)
            d.ctrl[6] = force
            d.ctrl[7] = force
            if self.config.physics.gravity_feedforward:
                d.qfrc_applied[self.dadr] = d.qfrc_bias[self.dadr]
            if k == K - 1:
                self._qpos_sampled[:] = d.qpos  # the state the sensors (and the camera) sample
            mujoco.mj_step(m, d)
        self.step_index += 1
        self.physics_s += time.perf_counter() - t0
        self.last_output = self._output()
        return self.last_output

    # ------------------------------------------------------------------ outputs
    def _frame(self, site: int) -> np.ndarray:
        return _X(self.data.site_xpos[site], self.data.site_xmat[site])

    def _body_phi(self, body: int, X_WA: np.ndarray) -> np.ndarray:
        """phi of one body about frame A's origin, in A (from the model's inertial data)."""
        m, d = self.model, self.data
        R_AW = X_WA[:3, :3].T
        p = R_AW @ (d.xipos[body] - X_WA[:3, 3])
        R = R_AW @ d.ximat[body].reshape(3, 3)
        return phi_from_body(m.body_mass[body], p, np.diag(m.body_inertia[body]), R)

    def _phi_gripper_S(self, X_WS: np.ndarray) -> np.ndarray:
        """True phi of tool and jaws in S; it only changes when the jaws move, so it is cached on their
        positions to 0.1 um (a jaw that moved less changes phi by under 1e-8 kg m)."""
        key = np.rint(self.data.qpos[self.jaw_qadr] * 1e7).tobytes()
        if key != self._phi_g_key:
            self._phi_g = sum(self._body_phi(b, X_WS) for b in (self.tool_body, self.jaw_a_body, self.jaw_b_body))
            self._phi_g_key = key
        return self._phi_g.copy()

    def _jaws_touch_part(self) -> bool:
        d, gb = self.data, self.model.geom_bodyid
        for i in range(d.ncon):
            b1, b2 = gb[d.contact[i].geom[0]], gb[d.contact[i].geom[1]]
            if (b1 in self.jaw_body and b2 in self.body_part) or (b2 in self.jaw_body and b1 in self.body_part):
                return True
        return False

    def _jaw_contacts(self) -> dict[int, set[int]]:
        """Part body -> the jaw bodies it touches now."""
        d = self.data
        touch: dict[int, set] = {}
        for i in range(d.ncon):
            c = d.contact[i]
            b1 = self.model.geom_bodyid[c.geom[0]]
            b2 = self.model.geom_bodyid[c.geom[1]]
            for jb, pb in ((b1, b2), (b2, b1)):
                if jb in self.jaw_body and pb in self.body_part:
                    touch.setdefault(int(pb), set()).add(int(jb))
        return touch

    def _grasped_part(self) -> str:
        held = sorted(self.body_part[b] for b, js in self._jaw_contacts().items() if len(js) == 2)
        return held[0] if held else ""

    def _gripper_sample(self) -> GripperSample:
        d = self.data
        geo = self.cell.gripper.geometry
        width = self.jaw_sensor.read(geo.gap_min_m + float(d.qpos[self.jaw_qadr].sum()))
        speed = float(np.abs(d.qvel[self.jaw_dadr]).max())
        closing = self.pneumatic.target_closed
        target = -1.0 if closing else 1.0
        settled = (not self.pneumatic.busy and speed < _JAW_SPEED_STOPPED_MPS
                   and abs(self.pneumatic.pressure - target) < 0.05)
        if closing:
            phase = "closed" if settled else "closing"
        else:
            phase = "open" if settled else "opening"
        return GripperSample(phase, width)

    def _output(self) -> StepOutput:
        m, d = self.model, self.data
        sd = d.sensordata
        X_WS = self._frame(self.site_S)
        R_WS = X_WS[:3, :3]
        g_S = R_WS.T @ G_W
        f_S = sd[self._sens["jr3_force"]].copy()
        tau_S = sd[self._sens["jr3_torque"]].copy()
        spec_S = sd[self._sens["jr3_acc"]].copy()
        w_S = sd[self._sens["jr3_gyro"]].copy()
        acc6 = np.zeros(6)
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, self.site_S, acc6, 1)
        alpha_S = acc6[:3].copy()
        wrench = np.concatenate([f_S, tau_S])
        jr3 = self.jr3.sample(wrench, spec_S, alpha_S, self.cycle_s)
        imu = self.adis.sample(sd[self._sens["adis_gyro"]].copy(), sd[self._sens["adis_acc"]].copy())
        q_motor = sd[self._enc_slice()]
        enc = self.encoders.position_rad(q_motor)
        vel = (enc - self._enc_last) / self.cycle_s
        self._enc_last = enc
        effort = d.actuator_force[:6] + (d.qfrc_bias[self.dadr] if self.config.physics.gravity_feedforward else 0.0)
        robot = RobotStateSample(enc, vel, effort.copy(), self.q_sp.copy(), self.fault,
                                 self.n_received, self.n_held, self.n_refused,
                                 self._holding and self.fault.code == FaultCode.NONE, self._last_command_age)
        depth = None
        if self.step_index == frame_step(self._next_frame, self.steps_per_s, self.config.depth_rate_hz):
            if self._depth is not None:
                depth = self._depth.frame(d, self._next_frame, self.step_index, self.stamp_ns)
            elif self._depth_worker is not None:
                self._depth_worker.submit(self._qpos_sampled, self._next_frame, self.step_index, self.stamp_ns)
            self._next_frame += 1
        return StepOutput(
            step=self.step_index, stamp_ns=self.stamp_ns, robot=robot,
            jr3_force_n=jr3.force_n, jr3_torque_nm=jr3.torque_nm, jr3_accel_mps2=jr3.accel_mps2,
            jr3_angaccel_radps2=jr3.angaccel_radps2, imu_gyro_radps=imu.gyro_radps, imu_accel_mps2=imu.accel_mps2,
            gripper=self._gripper_sample(), depth=depth,
            truth=self._truth(X_WS, wrench, spec_S + g_S, g_S, w_S, alpha_S, q_motor),
        )

    def _truth(self, X_WS, wrench, a_S, g_S, w_S, alpha_S, q_motor) -> Truth:
        d = self.data
        X_WO = dict(zip(self.part_body, _X_many(d.xpos[self._part_body_ids], d.xmat[self._part_body_ids])))
        X_WG = self._frame(self.site_G)
        held = self._grasped_part()
        X_GO = phi = None
        if held:
            b = self.part_body[held]
            X_GO = inv_X(X_WG) @ X_WO[held]
            phi = self._body_phi(b, X_WS)
        phi_g = self._phi_gripper_S(X_WS)
        q_link = q_motor.copy()
        if self.config.physics.flexible_joints:
            q_link = q_link + d.qpos[self.flex_qadr]
        p_W_com = dict(zip(self.part_body, d.xipos[self._part_body_ids].copy()))
        return Truth(X_WO, dict(self.part_kind), held, X_GO, phi, phi_g, X_WG, X_WS, wrench,
                     a_S, g_S, w_S, alpha_S, q_link, self.jr3.bias_wrench + self.jr3.drift_wrench + self.jr3.thermal_wrench,
                     p_W_com, {} if self.shuttle is None else self.shuttle.taken)

    @property
    def depth_camera(self):
        """The camera that renders frames (a DepthCamera; in process mode its DepthTimings), for its
        timing statistics ``render_s`` and ``noise_s``."""
        if self._depth is not None:
            return self._depth
        return self._depth_worker.cam if self._depth_worker is not None else None

    @property
    def depth_frames_dropped(self) -> int:
        return self._depth_worker.dropped if self._depth_worker is not None else 0

    def close(self) -> None:
        if self._depth is not None:
            self._depth.close()
            self._depth = None
        if self._depth_worker is not None:
            self._depth_worker.close()
            self._depth_worker = None
