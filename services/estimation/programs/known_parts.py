"""The known-part cycle (paper Sec. III-C, IV-B): piston rods picked with inner grasps, their grasp
pose estimated from inertial parameters during the transfer, and placed into the feeder.

vision inner-grasp pose -> approach with the jaws closed (the gripper alone at rest on the way: the
JR3 offset) -> open the jaws inside the bore (short of a square hold: let go, nothing lifted) ->
depart -> transfer to above the feeder with the sinusoids superposed on the hand joints,
estimating every cycle -> in the cycle the stop rule fires: pose hypotheses, the grasp pose, the
place pose X_WG = X_WF inv(X_GO), and the switch to the time-optimal place trajectory (the
transfer is aborted and the new target set in that same cycle) -> descend onto the pins (a rod
whose small end rests on its pin's top is turned onto it), close the jaws to release, retreat. If
the transfer ends before the rule fires, another estimation step runs at the pre-place pose (Fig.
6); after ``max_estimation_steps`` the part goes to the reject place (the drop-off bin), reported
as such. The next vision request goes out as soon as the arm has left the camera's view.
"""
from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from binpick.geometry.transforms import rot_z
from binpick.msgs.vision_reasons import TILTED_FACE
from binpick.robot.errors import RobotKinematicsError
from services.estimation.controller import Controller
from services.estimation.inertial import StopRule, is_physically_consistent
from services.estimation.known_part.estimation_step import excite_in_place
from services.estimation.known_part.excitation_choice import make_excitation
from services.estimation.known_part.grasp_pose import bore_sides, known_part_description, place_pose
from services.estimation.known_part.inner_grasp_gap import smallest_gap_within
from services.estimation.known_part.static_load import com_G_at_height, tare_now
from services.estimation.known_part.reference import load_reference, load_threshold
from services.estimation.known_part.transfer_estimation import TransferEstimation
from services.estimation.motion import SinusoidalExcitation
from services.estimation.primitives import grip, measure_force, move_joints, move_linear, wait_s
from services.estimation.programs.unknown_objects import (GRAVITY_MPS2, alternatives, dropoff_pose, push_when_stuck,
                                                          wait_for_pose)

GRASP = "inner"
MAX_REGRASPS = 2  # turns of the jaws towards the part's centre of mass before the depart
# The descent onto the pins stops at this multiple of the contact force: the pins' chamfers push
# the held part sideways (it slides in the jaws and the arm gives) until both bores are over their pins.
PLACE_CONTACT_FORCE_SCALE = 2.5
# Working the part onto the pins after the contact (see insert_compliant).
INSERT_STEPS = 10
INSERT_STEP_M = 0.001
COMPLY_MM_PER_N = 0.08
COMPLY_STEP_MAX_M = 0.0015
COMPLY_DONE_N = 2.0
# A rod whose small end came down beside its pin rests on the pin's top, the big end on its own pin
# (the angle about the approach axis 1-3 deg off: 3-7 mm at the small end, more than the pin's
# 1.5 mm clearance and chamfer take; in full bins those picks were not seated, 0 of 5 from 2 deg).
# The shallow inner grasp lets it pivot, so the descent meets no contact force; the wrist feels the
# pin carry part of its weight. Then the gripper turns about the big pin's axis by these angles in
# turn, lifted clear of the pins, and comes down again, until nothing carries the rod.
SEAT_SEARCH_DEG = (1.0, -1.0, 2.0, -2.0, 3.0, -3.0)
SEAT_SUPPORT_MAX_N = 2.0    # more than this carried by the fixture ...
SMALL_END_LEVER_MIN_M = 0.10  # ... this far out from the big pin (the small pin: 0.14 m): on the small pin's top
SEAT_SEARCH_LIFT_M = 0.008  # clear of the pins (6 mm) before a turn
# A load heavier than this times the part's nominal mass is more than one part (a second rod hooked
# on the first; the static measurement at the depart reads one rod within about 10%): set back.
LOAD_MASS_MAX_RATIO = 1.3
# Jaws that open to less than a bore this far off the TCP axis gives are not holding the bore vision
# aimed at square (it moved, or the part tilts in the jaws: in full bins such holds opened to
# 16-22 mm against 26-28 mm for square ones, and hung 27-56 deg tilted after the depart, which no
# pose hypothesis explains): let go before anything is lifted out.
BORE_OFF_AXIS_MAX_M = 0.004


def lowered(X_WG: np.ndarray, dz_m: float) -> np.ndarray:
    """X_WG moved by dz_m along z_W (negative: down)."""
    X = X_WG.copy()
    X[2, 3] += dz_m
    return X


def along_approach(X_WG: np.ndarray, d_m: float) -> np.ndarray:
    """X_WG moved by d_m along its own approach axis z_G (positive: on into the part, negative: back)."""
    X = X_WG.copy()
    X[:3, 3] += d_m * X_WG[:3, 2]
    return X


def feeder_preplace_nominal(ctl: Controller, R_WG: np.ndarray) -> np.ndarray:
    """Where the transfer heads before the grasp pose is known: the TCP above the feeder's first
    pin (the big bore's seat) at the pre-place height, with the gripper's current orientation."""
    cfg = ctl.config
    X = np.eye(4)
    X[:3, :3] = R_WG
    X[:3, 3] = ctl.arm.cell.feeder.X_WF[:3, 3] + np.array([0.0, 0.0, cfg.place_clearance_m])
    return X


def inner_pick(ctl: Controller, est: TransferEstimation, X_WG_top: np.ndarray) -> Generator[None, None, tuple[str, float, float]]:
    """Approach with the jaws closed, take the rest reference, open the jaws inside the hole, depart;
    returns (outcome, measured mass kg, direction of the part's centre of mass about z_G rad)."""
    cfg = ctl.config
    g = ctl.arm.cell.gripper.geometry
    # along the pose's approach: the optical axis, or a tilted bore's own axis (the rod then hangs
    # square in the jaws)
    X_pre = along_approach(X_WG_top, -cfg.approach_clearance_m)
    X_grasp = along_approach(X_WG_top, cfg.inner_grasp_depth_m)
    try:
        q_pre = ctl.arm.ik_gripper(X_pre, ctl.setpoint.position_rad)
        ctl.arm.ik_gripper(X_grasp, q_pre)
    except RobotKinematicsError as exc:
        ctl.event("approach", "instant", f"unreachable: {exc}")
        return "unreachable", 0.0, 0.0
    ctl.event("approach", "start")
    # Into the bore with the jaws closed, before the gripper's calibration below sees them move (a
    # push ends with them open: every approach after one came down open onto the rod's ring).
    if not ctl.frame.gripper_closed:
        yield from grip(ctl, "close")
    # The gripper alone in free motion: its inertial parameters and the accelerometers' biases are
    # calibrated on the way (Eq. 4 then subtracts the calibrated gripper).
    # Every frame from the approach's start to the rest's end is fed, once each (move_joints asks its
    # hook after each cycle but the last).
    est.reset()
    est.begin_approach(ctl.frame)
    yield from move_joints(ctl, q_pre, abort=lambda: est.approach_cycle(ctl.frame))
    est.approach_cycle(ctl.frame)
    # The gripper alone, still: the JR3 offset reference for the estimation (and the contact tare).
    for _ in range(max(1, int(round(cfg.settle_s / cfg.dt_s)))):
        yield
        est.approach_cycle(ctl.frame)
    w_sum = np.zeros(6)
    ctl.event("rest", "start", f"{cfg.rest_cycles} samples of the gripper alone")
    for _ in range(cfg.rest_cycles):
        yield
        est.add_rest(ctl.frame)
        w_sum += np.r_[ctl.frame.force_S_n, ctl.frame.torque_S_nm]
    tare = GripperAtRest(w_sum / cfg.rest_cycles, ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3])
    f_tare = tare.w_S[:3]
    ctl.event("rest", "end")
    outcome = yield from move_linear(ctl, X_grasp, watch_contact_n=cfg.contact_force_n, f_ref_S_n=f_tare)
    ctl.event("approach", "end", outcome)
    if outcome == "contact":
        yield from move_linear(ctl, X_pre)
        return "collision", 0.0, 0.0
    ctl.event("grasp", "start")
    yield from grip(ctl, "open")
    if ctl.frame.gripper_width_m > g.gap_max_m - cfg.jaw_empty_margin_m:
        ctl.event("grasp", "end", "empty: jaws opened fully, no bore")
        yield from grip(ctl, "close")
        yield from move_linear(ctl, X_pre)
        return "empty", 0.0, 0.0
    ctl.event("grasp", "end", f"opened to {ctl.frame.gripper_width_m * 1000:.1f} mm")
    gap_min_m = square_hold_gap_min_m(ctl, est)
    outcome = "held" if ctl.frame.gripper_width_m >= gap_min_m else off_axis(ctl, gap_min_m)
    if outcome == "held" and cfg.regrasp_angle_deg < 90.0:
        outcome = yield from align_jaws_with_part(ctl, est, X_grasp, tare, gap_min_m)
    if outcome != "held":
        yield from grip(ctl, "close")  # let go inside the bore, not lift the part out with the retreat
        yield from move_linear(ctl, X_pre)
        return outcome, 0.0, 0.0
    ctl.event("depart", "start")
    # The part hangs below the jaw tips: lift it clear of the bin's walls before the transfer.
    box = ctl.arm.cell.bin
    X_depart = X_grasp.copy()  # straight up from where the part was taken
    X_depart[:3, :3] = ctl.arm.X_WG(ctl.setpoint.position_rad)[:3, :3]  # as turned by a regrasp
    X_depart[2, 3] = max(X_pre[2, 3], box.floor_centre_W[2] + box.wall_height_m + cfg.depart_above_walls_m)
    yield from move_linear(ctl, X_depart)
    w_measured = yield from measure_wrench(ctl, cfg.tare_cycles)
    w_held = held_load_S(ctl, tare, w_measured)
    down_S = ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    mass_kg = float(-w_held[:3] @ down_S / GRAVITY_MPS2)
    c_G = com_G(ctl, est, w_held)
    yaw = float(np.arctan2(c_G[1], c_G[0]))
    ctl.event("depart", "end", f"measured mass {mass_kg * 1000:.1f} g, centre of mass at {np.rad2deg(yaw):+.0f} deg about z_G, "
              f"{np.hypot(c_G[0], c_G[1]) * 1000:.1f} mm off the axis")
    if mass_kg < cfg.min_part_mass_kg:
        yield from grip(ctl, "close")
        return "lost", mass_kg, yaw
    if mass_kg > LOAD_MASS_MAX_RATIO * est.part.mass_kg:
        # a second rod hooked on the first: the estimate would never match one rod (the stop rule
        # rejected every such load after the whole transfer), so both go back where they came from
        yield from set_back(ctl, X_grasp, X_depart, w_measured[:3])
        return f"more than one part ({mass_kg * 1000:.0f} g): set back", mass_kg, yaw
    return "held", mass_kg, yaw


def square_hold_gap_min_m(ctl: Controller, est: TransferEstimation) -> float:
    """The smallest jaw gap of a square hold in the part's largest bore (``BORE_OFF_AXIS_MAX_M``)."""
    g = ctl.arm.cell.gripper.geometry
    radius_m = 0.5 * max(b.diameter_m for b in est.part.bores)
    return smallest_gap_within(BORE_OFF_AXIS_MAX_M, radius_m, bore_sides(est.part.name), g.jaw_thickness_m, g.jaw_width_m)


def off_axis(ctl: Controller, gap_min_m: float) -> str:
    return f"jaws off the bore's axis (opened to {ctl.frame.gripper_width_m * 1000:.1f} mm, a square hold {gap_min_m * 1000:.1f} mm or more)"


def set_back(ctl: Controller, X_grasp: np.ndarray, X_depart: np.ndarray, f_loaded_S_n: np.ndarray) -> Generator[None, None, None]:
    """Lower the load back to where it was lifted (stopping when it touches down: the wrist then
    feels less than ``f_loaded_S_n``, the force with the load hanging), let go (close the jaws), and
    rise to the depart height."""
    ctl.event("set_back", "start")
    X_down = X_depart.copy()
    X_down[2, 3] = X_grasp[2, 3]
    outcome = yield from move_linear(ctl, X_down, watch_contact_n=ctl.config.contact_force_n, f_ref_S_n=f_loaded_S_n)
    yield from grip(ctl, "close")
    yield from move_linear(ctl, X_depart)
    ctl.event("set_back", "end", "touched down" if outcome == "contact" else "at the grasp height")


@dataclass(frozen=True)
class GripperAtRest:
    """The gripper alone at rest before the grasp: its wrench [f; tau] in S and the sensor's
    orientation then, so that it can be carried to another one (:func:`.static_load.tare_now`)."""

    w_S: np.ndarray
    R_WS: np.ndarray


def held_load_S(ctl: Controller, tare: GripperAtRest, w_S: np.ndarray) -> np.ndarray:
    """The held load's static wrench: ``w_S`` less the gripper alone at the wrist's present orientation."""
    phi_gripper = ctl.arm.cell.phi_gripper_S(ctl.arm.cell.gripper.geometry.gap_min_m)
    return w_S - tare_now(tare.w_S, phi_gripper, tare.R_WS, ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3])


def com_G(ctl: Controller, est: TransferEstimation, w_load_S: np.ndarray) -> np.ndarray:
    """The held part's centre of mass (3,) in G from its static wrench, at the height a square hold
    in the part's bore puts it (the grasp depth below the part's top face)."""
    part = est.part
    height = float(part.p_OC[2]) + 0.5 * part.thickness_m - ctl.config.inner_grasp_depth_m
    return com_G_at_height(w_load_S, ctl.arm.cell.X_SG, height)


def com_yaw_G(ctl: Controller, est: TransferEstimation, w_load_S: np.ndarray) -> float:
    """Direction (rad about z_G, from x_G) in which the held part's centre of mass lies."""
    c = com_G(ctl, est, w_load_S)
    return float(np.arctan2(c[1], c[0]))


def measure_wrench(ctl: Controller, cycles: int) -> Generator[None, None, np.ndarray]:
    """Mean JR3 wrench [f (N); tau (N m)] in S over ``cycles`` cycles at rest, after settling."""
    yield from wait_s(ctl, ctl.config.settle_s)
    total = np.zeros(6)
    for _ in range(cycles):
        yield
        total += np.r_[ctl.frame.force_S_n, ctl.frame.torque_S_nm]
    return total / cycles


def align_jaws_with_part(ctl: Controller, est: TransferEstimation, X_grasp: np.ndarray, tare: GripperAtRest,
                         gap_min_m: float = 0.0) -> Generator[None, None, str]:
    """Lift the part a little and find from the static torque where its centre of mass lies about the
    approach axis; if it lies far from the jaws' closing direction x_G (the part could roll about the
    line through the two jaw contacts: a shallow inner grasp resists that only weakly), set it down,
    close the jaws, turn the gripper about z_G so x_G points at the centre of mass, and grasp again
    (up to ``MAX_REGRASPS`` times). Returns "held", "lost", or why the jaws no longer hold the
    bore square after a turn (opened to less than ``gap_min_m``)."""
    cfg = ctl.config
    for _ in range(MAX_REGRASPS + 1):
        X_lift = lowered(X_grasp, cfg.regrasp_lift_m)
        yield from move_linear(ctl, X_lift)
        w = held_load_S(ctl, tare, (yield from measure_wrench(ctl, cfg.tare_cycles)))
        if float(np.linalg.norm(w[:3])) < cfg.min_part_mass_kg * GRAVITY_MPS2:
            return "lost"
        delta = com_yaw_G(ctl, est, w)
        delta = float(np.mod(delta + 0.5 * np.pi, np.pi) - 0.5 * np.pi)  # the jaws are symmetric: within +-90 deg
        yield from move_linear(ctl, X_grasp)
        if abs(np.rad2deg(delta)) <= cfg.regrasp_angle_deg:
            return "held"
        # A small lift leaves the part's far end on the floor (it cannot swing away), which also
        # skews the measured direction by the floor's reaction: turn, then measure again.
        ctl.event("regrasp", "start", f"centre of mass {np.rad2deg(delta):+.0f} deg from the jaws' closing direction")
        yield from grip(ctl, "close")
        X_grasp = X_grasp.copy()
        X_grasp[:3, :3] = X_grasp[:3, :3] @ rot_z(delta)
        try:
            q_turn = ctl.arm.ik_gripper(X_grasp, ctl.setpoint.position_rad)
        except RobotKinematicsError as exc:
            ctl.event("regrasp", "end", f"cannot turn: {exc}")
            yield from grip(ctl, "open")
            return "held"
        yield from move_joints(ctl, q_turn)
        yield from grip(ctl, "open")
        ctl.event("regrasp", "end", f"turned {np.rad2deg(delta):+.0f} deg, opened to {ctl.frame.gripper_width_m * 1000:.1f} mm")
        if ctl.frame.gripper_width_m < gap_min_m:
            return off_axis(ctl, gap_min_m)
    return "held"


def insert_compliant(ctl: Controller, f_ref_S: np.ndarray, X_WG_place: np.ndarray, f_stop_n: float) -> Generator[None, None, str]:
    """After the descent stopped on a contact, work the held part down onto the pins: the pins'
    chamfers push it towards its seat and the arm gives elastically, so releasing there would let
    the arm spring back and drag the part off again. Each step measures the contact force on the
    part, F_c = -(f - f_ref) (the sensor's force on the load less the load's weight), moves the
    commanded TCP along its horizontal part (``COMPLY_MM_PER_N``, at most ``COMPLY_STEP_MAX_M``)
    and down by up to ``INSERT_STEP_M`` towards the place pose unless the part is already pressed
    with ``f_stop_n``. Ends when the place height is reached or the part is pressed home with
    little sideways force. Returns "seated" (place height reached), "pressed" or "steps used"."""
    for _ in range(INSERT_STEPS):
        f_S = yield from measure_force(ctl, ctl.config.tare_cycles)
        F_c_W = -(ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3] @ (f_S - f_ref_S))
        F_h = np.array([F_c_W[0], F_c_W[1], 0.0])
        X = ctl.arm.X_WG(ctl.setpoint.position_rad)
        dz = X[2, 3] - X_WG_place[2, 3]
        pressed = F_c_W[2] > 0.8 * f_stop_n
        sideways_ok = float(np.linalg.norm(F_h)) < COMPLY_DONE_N
        if dz <= 2e-4 and sideways_ok:
            return "seated"
        if pressed and sideways_ok:
            return "pressed"
        step = F_h * COMPLY_MM_PER_N * 1e-3
        n = float(np.linalg.norm(step))
        if n > COMPLY_STEP_MAX_M:
            step *= COMPLY_STEP_MAX_M / n
        X[:3, 3] += step
        if not pressed and dz > 0.0:
            X[2, 3] -= min(INSERT_STEP_M, dz)
        yield from move_linear(ctl, X, watch_contact_n=f_stop_n, f_ref_S_n=f_ref_S)
    return "steps used"


def fixture_support(ctl: Controller, w_ref_S: np.ndarray) -> Generator[None, None, tuple[float, float]]:
    """What something under the held part carries now, against ``w_ref_S`` (the wrench with the part
    hanging free): the upward force (N) and how far from the TCP's vertical it acts (m; the
    horizontal torque about the sensor over that force)."""
    w_S = yield from measure_wrench(ctl, ctl.config.tare_cycles)
    R_WS = ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3]
    F_W = -(R_WS @ (w_S[:3] - w_ref_S[:3]))
    tau_W = -(R_WS @ (w_S[3:] - w_ref_S[3:]))
    support = float(F_W[2])
    return support, float(np.hypot(tau_W[0], tau_W[1])) / max(abs(support), 1e-6)


def on_the_small_pin(support_n: float, lever_m: float) -> bool:
    return support_n > SEAT_SUPPORT_MAX_N and lever_m > SMALL_END_LEVER_MIN_M


def turned_about_z(X_WG: np.ndarray, angle_rad: float) -> np.ndarray:
    """X_WG turned by ``angle_rad`` about the vertical through its TCP (the big bore, on its pin)."""
    X = X_WG.copy()
    X[:3, :3] = rot_z(angle_rad) @ X_WG[:3, :3]
    return X


def seat_by_turning(ctl: Controller, w_ref_S: np.ndarray, X_WG_place: np.ndarray, f_stop_n: float) -> Generator[None, None, str]:
    """At the place pose: if the fixture carries more than ``SEAT_SUPPORT_MAX_N`` of the part, at
    the small pin's distance from the TCP or further (``SMALL_END_LEVER_MIN_M``: a part pressed
    down on both pins is carried nearer its centre), lift clear of the pins, turn about the big
    pin's axis by the next of ``SEAT_SEARCH_DEG`` and come down again (stopping on ``f_stop_n``),
    until that is no longer so. Returns "" when it was not so at first, else what the search found."""
    support, lever = yield from fixture_support(ctl, w_ref_S)
    if not on_the_small_pin(support, lever):
        return ""
    first = f"{support:.1f} N carried {lever * 1000:.0f} mm out"
    for angle_deg in SEAT_SEARCH_DEG:
        X_down = turned_about_z(X_WG_place, np.deg2rad(angle_deg))
        X_now = ctl.arm.X_WG(ctl.setpoint.position_rad)
        yield from move_linear(ctl, lowered(X_now, max(0.0, X_WG_place[2, 3] + SEAT_SEARCH_LIFT_M - X_now[2, 3])))
        try:
            q_turned = ctl.arm.ik_gripper(lowered(X_down, SEAT_SEARCH_LIFT_M), ctl.setpoint.position_rad)
        except RobotKinematicsError:
            continue
        yield from move_joints(ctl, q_turned)
        yield from move_linear(ctl, X_down, watch_contact_n=f_stop_n, f_ref_S_n=w_ref_S[:3], speed_scale=ctl.config.place_speed_scale)
        support, lever = yield from fixture_support(ctl, w_ref_S)
        if not on_the_small_pin(support, lever):
            return f"down on the pins after turning {angle_deg:+.0f} deg ({first} before)"
    return f"still on the small pin ({support:.1f} N, {lever * 1000:.0f} mm out) after turning up to {max(SEAT_SEARCH_DEG):.0f} deg each way"


def away_from_limits(q_rad: np.ndarray, ctl: Controller, margin_rad: float = 0.35) -> np.ndarray:
    """The same pose with a wrist joint moved by a full turn when that keeps it further from its
    limits: a time-optimal motion that starts moving (the switch) may overshoot a target next to a
    limit."""
    q = q_rad.copy()
    lo, hi = ctl.limits.lower_rad, ctl.limits.upper_rad
    for j in (3, 5):
        if min(q[j] - lo[j], hi[j] - q[j]) >= margin_rad:
            continue
        for alt in (q[j] - 2 * np.pi, q[j] + 2 * np.pi):
            if min(alt - lo[j], hi[j] - alt) > min(q[j] - lo[j], hi[j] - q[j]):
                q[j] = alt
    return q


def known_parts(ctl: Controller) -> Generator[None, None, str]:
    cfg = ctl.config
    cell = ctl.arm.cell
    part = known_part_description(cfg.known_part)
    # Dedicated estimation runs (no switch) make the reference file; they need none.
    reference = load_reference(cfg.known_part) if cfg.stop_rule else part.reference_features
    calibrated = load_threshold(cfg.known_part) if cfg.stop_rule else None
    threshold = calibrated if calibrated is not None else StopRule.threshold_for(cfg.stop_confidence)
    est = TransferEstimation(cell, part, reference, threshold, cfg.inner_grasp_depth_m, cfg.stop_min_cycles,
                             switch=cfg.stop_rule, params=ctl.arm.params, dt_s=cfg.dt_s,
                             refine=cfg.refine_inner_grasp)
    exc = (make_excitation(cfg.excitation_amplitude_rad, cfg.excitation_base_frequency_hz, cfg.excitation_ramp_s)
           if cfg.excitation else None)
    transfer_limits = ctl.limits.reduced(*exc.peaks()) if exc is not None else ctl.limits
    q_drop = ctl.arm.ik_gripper(dropoff_pose(ctl), ctl.setpoint.position_rad)
    ctl.arm.set_payload(None)  # a restart after a drive fault may find one set
    ctl.event("run", "start", f"known parts ({cfg.known_part}), inner grasps, stop threshold {threshold:.2f}")
    yield from grip(ctl, "close")
    yield from move_joints(ctl, q_drop)
    ctl.request_vision(GRASP)
    # failures_in_row counts attempts and replies without a pose since the last pose: a fresh pose
    # starts it again (in a pile of rods the pile shifts with every failed attempt, and retrying
    # placed more rods than ending the run after four failed attempts in a row, or than keeping
    # failed spots out of later frames: 9 picks in 59 attempts on bins 1000-1001 against 2 in 9, or
    # 2 in 21 with a spot kept out after two failures)
    attempts = failures_in_row = 0
    candidates: list = []
    failed_at: list[np.ndarray] = []  # failed grasps of the current frame set
    pushed_W: list[np.ndarray] = []  # the spots pushed since vision's last pose
    while True:
        if not candidates:
            reply, failures_in_row, stop = yield from wait_for_pose(ctl, GRASP, failures_in_row, lambda: failed_at)
            # rods leaning on each other show no bore from above: push through where vision
            # looked (as the unknown-object cycle does), then ask again
            if (yield from push_when_stuck(ctl, stop, reply, pushed_W, q_drop, cfg.known_part_rearrangements_in_row,
                                           lambda reason: reason.startswith(TILTED_FACE), cfg.known_part_push_min_length_m)):
                failures_in_row = 0
                failed_at = []
                ctl.request_vision(GRASP)
                continue
            if stop:
                return stop + (f" after {len(pushed_W)} pushes" if pushed_W else "")
            pushed_W = []
            candidates = [c.X_WG for c in alternatives(reply)]
            failed_at = []
        X_WG = candidates.pop(0)
        attempts += 1
        ctl.event("attempt", "start", f"attempt {attempts} at x={X_WG[0, 3]:.3f} y={X_WG[1, 3]:.3f} z={X_WG[2, 3]:.3f} m")
        outcome, mass_kg, com_yaw = yield from inner_pick(ctl, est, X_WG)
        if outcome != "held":
            ctl.event("attempt", "end", f"failed: {outcome}")
            failures_in_row += 1
            failed_at.append(X_WG[:3, 3].copy())
            candidates = [c for c in candidates if min(np.linalg.norm(c[:2, 3] - p[:2]) for p in failed_at) > cfg.retry_clearance_m]
            if failures_in_row >= cfg.max_consecutive_failures:
                return f"stopped after {failures_in_row} failed attempts in a row"
            if cfg.max_attempts and attempts >= cfg.max_attempts:
                return "attempts used up"
            if not candidates:
                yield from move_joints(ctl, q_drop)
                ctl.request_vision(GRASP, failed_at, cfg.retry_clearance_m)
            continue
        candidates = []
        result = yield from transfer_and_place(ctl, est, exc, transfer_limits, q_drop, mass_kg, com_yaw)
        ctl.event("attempt", "end", result)
        if ctl.vision.pending_stamp_ns is None:
            # the arm stayed in the camera's view until the switch (or the run is sequential): ask
            # now, away from the bin
            ctl.request_vision(GRASP)
        failures_in_row = 0 if result.startswith("placed") else failures_in_row + 1
        if cfg.max_attempts and attempts >= cfg.max_attempts:
            return "attempts used up"


class _Estimation:
    """The abort hook of the transfer: the next vision request once the arm is out of view, one
    :class:`TransferEstimation` cycle with its estimate published, and in the cycle the rule fires the
    grasp pose, the place pose and the switch (returns True)."""

    def __init__(self, ctl: Controller, estimation: TransferEstimation):
        self.ctl, self.estimation = ctl, estimation
        self.vision_requested = False
        self.choice = None
        self.X_WG_place = None
        self.q_place = self.q_preplace = None
        self.switch_cycle = None
        self.last_note = ""

    def request_vision_when_clear(self) -> bool:
        """The next vision request, once the arm is out of the camera's view (an abort hook that
        never aborts: the place and reject motions run it too)."""
        ctl = self.ctl
        if not self.vision_requested and not ctl.config.sequential and not ctl.view.arm_occludes_bin(ctl.setpoint.position_rad):
            self.vision_requested = True
            ctl.event("vision_request", "instant", "arm out of view")
            ctl.request_vision(GRASP)
        return False

    def __call__(self) -> bool:
        ctl = self.ctl
        cfg = ctl.config
        self.request_vision_when_clear()
        r = self.estimation.cycle(ctl.frame)
        k = self.estimation.cycle_index
        if r.inertial is not None:
            ctl.publish_inertial(r.inertial)
            if r.inertial.projected:
                ctl.count("inertial_estimates_projected")
            if not is_physically_consistent(r.inertial.phi):
                # the projection makes this impossible; a check that it stays so
                ctl.count("physically_inconsistent_used")
        if r.note:
            ctl.count("hypotheses_all_pruned")
            if r.note != self.last_note:  # once per kind, not every cycle it repeats
                ctl.event("hypotheses", "instant", f"cycle {k}: {r.note}")
            self.last_note = r.note
        if not r.fired_now:
            return False
        choice = r.choice
        ctl.publish_grasp_pose(choice.out)
        # the place pose is computed with the held part's weight in the arm's deflection (about
        # 0.5 mm at the TCP for a rod): the feeder's pins leave little room
        ctl.arm.set_payload(r.inertial.phi)
        X_place = lowered(place_pose(ctl.arm.cell.feeder.X_WF, choice.X_GO, self.estimation.part), cfg.place_drop_m)
        try:
            q_place = away_from_limits(ctl.arm.ik_gripper(X_place, ctl.setpoint.position_rad), ctl)
            q_pre = ctl.arm.ik_gripper(lowered(X_place, cfg.place_clearance_m), q_place)
        except RobotKinematicsError as err:
            ctl.event("hypotheses", "instant", f"cycle {k}: place pose unreachable: {err}")
            ctl.arm.set_payload(None)
            self.estimation.rule.reset()
            return False
        ctl.publish_place_pose(X_place)
        self.choice, self.X_WG_place, self.q_place, self.q_preplace = choice, X_place, q_place, q_pre
        self.switch_cycle = k
        h = choice.scored[0]
        ctl.event("switch", "instant", f"cycle {k} step {ctl.frame.step} estimation step {self.estimation.estimation_step}: "
                  f"skld {r.inertial.skld:.2f} < {self.estimation.threshold:.2f}, hypothesis {h.hypothesis.label} score {h.score:.2f}")
        return True


def expected_preplace(ctl: Controller, part, com_yaw_rad: float) -> np.ndarray:
    """The pre-place pose X_WG for the grasp the static wrench suggests (before the estimate): the
    big bore on the TCP axis at the nominal grasp depth, the part's x_O (towards its centre of mass)
    at ``com_yaw_rad`` about z_G. The transfer heads there, so the switch only corrects it."""
    X_GO = np.eye(4)
    X_GO[:3, :3] = rot_z(com_yaw_rad)
    X_GO[2, 3] = 0.5 * part.thickness_m - ctl.config.inner_grasp_depth_m
    X_place = lowered(place_pose(ctl.arm.cell.feeder.X_WF, X_GO, part), ctl.config.place_drop_m)
    return lowered(X_place, ctl.config.place_clearance_m)


def transfer_and_place(ctl: Controller, est: TransferEstimation, exc: SinusoidalExcitation | None, transfer_limits,
                       q_drop: np.ndarray, mass_kg: float, com_yaw_rad: float | None = None) -> Generator[None, None, str]:
    cfg = ctl.config
    R_WG = ctl.arm.X_WG(ctl.setpoint.position_rad)[:3, :3]
    X_target = feeder_preplace_nominal(ctl, R_WG) if com_yaw_rad is None else expected_preplace(ctl, est.part, com_yaw_rad)
    try:
        q_nominal = ctl.arm.ik_gripper(X_target, ctl.setpoint.position_rad)
    except RobotKinematicsError:
        q_nominal = ctl.arm.ik_gripper(feeder_preplace_nominal(ctl, R_WG), ctl.setpoint.position_rad)
    # the sinusoids swing the wrist about the target: keep it a full amplitude (and more) from its limits
    reach = float(np.abs(exc.amplitude_rad).sum(axis=1).max()) if exc is not None else 0.0
    q_nominal = away_from_limits(q_nominal, ctl, margin_rad=0.35 + reach)
    est.start(ctl.frame)
    estimation = _Estimation(ctl, est)
    ctl.event("transfer", "start", f"held {mass_kg * 1000:.1f} g, excitation {'on' if exc is not None else 'off'}")
    outcome = yield from move_joints(ctl, q_nominal, limits=transfer_limits, superposition=exc, abort=estimation)
    while outcome != "aborted" and est.estimation_step < cfg.max_estimation_steps and exc is not None:
        est.estimation_step += 1
        ctl.event("estimation_step", "start", f"step {est.estimation_step}: the transfer ended before the stop rule fired")
        outcome = yield from excite_in_place(ctl, exc, cfg.estimation_step_s, abort=estimation)
        ctl.event("estimation_step", "end", "switch" if outcome == "aborted" else "not converged")
    if outcome != "aborted":
        ctl.event("transfer", "end", "not converged: to the reject place")
        ctl.event("reject", "start")
        yield from move_joints(ctl, q_drop, abort=estimation.request_vision_when_clear)
        yield from grip(ctl, "close")  # an inner grasp releases by closing
        ctl.event("reject", "end")
        return "rejected: grasp pose not estimated"
    # The switch: this cycle already commands the time-optimal place trajectory.
    ctl.event("place_motion", "start", f"switch at estimation cycle {estimation.switch_cycle}")
    yield from move_joints(ctl, estimation.q_preplace, abort=estimation.request_vision_when_clear)
    ctl.event("transfer", "end", "at the pre-place pose")
    ctl.event("place", "start")
    # The part swings in the shallow inner grasp after the fast place motion: let it settle.
    yield from wait_s(ctl, cfg.place_settle_s)
    w_ref = yield from measure_wrench(ctl, cfg.tare_cycles)
    f_ref = w_ref[:3]
    outcome = yield from move_linear(ctl, estimation.X_WG_place, watch_contact_n=PLACE_CONTACT_FORCE_SCALE * cfg.contact_force_n, f_ref_S_n=f_ref,
                                     speed_scale=cfg.place_speed_scale)
    if outcome == "contact":
        insert = yield from insert_compliant(ctl, f_ref, estimation.X_WG_place, PLACE_CONTACT_FORCE_SCALE * cfg.contact_force_n)
        ctl.event("insert", "instant", insert)
    turned = yield from seat_by_turning(ctl, w_ref, estimation.X_WG_place, PLACE_CONTACT_FORCE_SCALE * cfg.contact_force_n)
    if turned:
        ctl.event("seat_search", "instant", turned)
    ctl.event("release", "start", outcome)
    yield from grip(ctl, "close")
    ctl.event("release", "end")
    ctl.arm.set_payload(None)
    yield from move_linear(ctl, lowered(estimation.X_WG_place, cfg.place_clearance_m))
    ctl.event("place", "end", outcome)
    return "placed" if outcome == "done" else f"placed after a contact ({outcome})"
