"""The pick-and-place cycle of Fig. 6 for unknown objects: grasp with the vision service's gripper
pose, drop at a position. The next pose is requested as soon as the arm has left the camera's view
during the transfer, so it is ready when the place motion ends (``sequential``: only after the place
motion, the robot waiting, as a conventional cell does)."""
from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from binpick.geometry.transforms import inv_X, make_X
from binpick.robot.errors import RobotKinematicsError
from services.estimation.controller import Controller
from services.estimation.programs.rearrange import PushPlan, far_from, plan_push, push
from services.estimation.primitives import grip, hold, move_joints, move_linear, wait_s
from services.estimation.vision_link import VisionPose

GRAVITY_MPS2 = 9.81


# Drop positions as shares of the drop-off's inner half-size: the centre, then the corners and the
# edges' middles, so dropped parts spread over the floor instead of stacking up into a tower that
# topples over the walls.
DROP_PATTERN = ((0.0, 0.0), (0.5, 0.5), (-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.0), (-0.5, 0.0), (0.0, 0.5), (0.0, -0.5))


def dropoff_pose(ctl: Controller, index: int | None = None, height_m: float | None = None) -> np.ndarray:
    """Gripper pose above the drop-off bin, approach axis down: above its centre, or (index) above
    drop position index of DROP_PATTERN (cycled); the TCP ``height_m`` above the drop-off floor
    (default ``dropoff_height_m``)."""
    box = ctl.arm.cell.dropoff
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    sx, sy = (0.0, 0.0) if index is None else DROP_PATTERN[index % len(DROP_PATTERN)]
    half = 0.5 * np.asarray(box.inner_size_m, dtype=float)
    h = ctl.config.dropoff_height_m if height_m is None else height_m
    X[:3, 3] = box.floor_centre_W + np.array([sx * half[0], sy * half[1], h])
    return X


@dataclass(frozen=True)
class Tare:
    """The gripper alone at the pre-grasp, at rest, approach axis down: mean JR3 force (S, N), torque
    (S, N m), and the mass they give (kg, see :func:`measure_wrench`; it holds the JR3's bias)."""

    force_S_n: np.ndarray
    torque_S_nm: np.ndarray
    mass_kg: float


def wait_vision(ctl: Controller) -> Generator[None, None, VisionPose]:
    """Hold until the outstanding request's reply takes effect; ask again, for the same frames,
    after a timeout."""
    while True:
        reply = ctl.vision.take(ctl.now_ns)
        if reply is not None:
            return reply
        if ctl.vision.timed_out(ctl.now_ns):
            ctl.count("vision_timeouts")
            ctl.ask_vision_again()
        yield from hold(ctl)


def wait_vision_logged(ctl: Controller, ready: VisionPose | None = None) -> Generator[None, None, VisionPose]:
    """:func:`wait_vision` between "wait_vision" events; the end event carries the robot's dead time.
    ``ready``: a reply already taken, used without waiting (dead time 0)."""
    t0 = ctl.now_ns
    ctl.event("wait_vision", "start")
    reply = ready if ready is not None else (yield from wait_vision(ctl))
    ctl.event("wait_vision", "end", reply.status, dead_time_s=(ctl.now_ns - t0) * 1e-9)
    return reply


NO_GRASPABLE_PART = "no graspable part"


def push_plan(ctl: Controller, reply: VisionPose, pushed_W: list[np.ndarray],
              prefer: Callable[[str], bool] | None = None, min_length_m: float = 0.0) -> PushPlan | None:
    """The push through the candidates of a reply without a pose (see :mod:`rearrange`), another
    part than those of ``pushed_W`` where there is one; ``prefer``: only the candidates whose
    reject reason it accepts, when one of them is such another part."""
    cfg = ctl.config
    found = [h for h in reply.hypotheses if h.p_W is not None]
    avoid_W = pushed_W if cfg.push_elsewhere else ()
    preferred = [h for h in found if prefer is not None and prefer(h.reason)]
    # the preferred candidates only while one of them has not been pushed yet: a push that left
    # the only preferred part where it was, pushed again, changes nothing (6 pushes in a row on one
    # rod ended bin 1006)
    if preferred and far_from(np.array([h.p_W for h in preferred]), avoid_W).any():
        found = preferred
    if not found:
        return None
    g = ctl.arm.cell.gripper.geometry
    reach_m = max(0.5 * g.gap_min_m + g.jaw_thickness_m, 0.5 * g.jaw_width_m, 0.5 * g.palm_x_m, 0.5 * g.palm_y_m)
    return plan_push(np.array([h.p_W for h in found]), np.array([h.score for h in found]), ctl.arm.cell.bin, reach_m,
                     lead_m=cfg.push_lead_m, length_m=cfg.push_length_m, depth_m=cfg.push_depth_m,
                     avoid_W=avoid_W, min_length_m=min_length_m)


def push_when_stuck(ctl: Controller, stop: str, reply: VisionPose, pushed_W: list[np.ndarray], q_drop: np.ndarray,
                    max_pushes: int | None = None, prefer: Callable[[str], bool] | None = None,
                    min_length_m: float = 0.0) -> Generator[None, None, bool]:
    """When the run would end for want of a graspable part and pushes in a row remain
    (``max_pushes``, by default ``max_rearrangements_in_row``), push through the reply's candidates
    (another part than those of ``pushed_W``, which it extends; see :func:`push_plan`) and return
    True: the caller asks vision again."""
    cfg = ctl.config
    limit = cfg.max_rearrangements_in_row if max_pushes is None else max_pushes
    if not stop.startswith(NO_GRASPABLE_PART) or len(pushed_W) >= limit:
        return False
    plan = push_plan(ctl, reply, pushed_W, prefer, min_length_m)
    if plan is None:
        return False
    pushed_W.append(plan.target_W)
    yield from push(ctl, plan, q_drop, cfg.approach_clearance_m, cfg.push_force_n, cfg.push_speed_scale, cfg.push_backoff_m)
    return True


def wait_for_pose(ctl: Controller, grasp_type: str, no_pose_in_row: int,
                  exclude_p_W: Callable[[], list[np.ndarray]],
                  first: VisionPose | None = None) -> Generator[None, None, tuple[VisionPose | None, int, str]]:
    """Wait for replies until one carries a pose. A reply without one adds to the replies without a
    pose in a row (``no_pose_in_row`` of them came before) and asks again, away from
    ``exclude_p_W()``; max_consecutive_failures of them end the run. ``first``: a reply already taken
    while the arm was busy, used before waiting (no dead time). Returns (reply, 0, "") or, when the
    run should end, (the last reply, replies without a pose in a row, the reason)."""
    cfg = ctl.config
    while True:
        reply = yield from wait_vision_logged(ctl, ready=first)
        first = None
        if reply.status == "bin empty":
            return reply, no_pose_in_row, "bin empty"
        if reply.status == "pose":
            return reply, 0, ""
        no_pose_in_row += 1
        if no_pose_in_row >= cfg.max_consecutive_failures:
            return reply, no_pose_in_row, f"{NO_GRASPABLE_PART} ({reply.status}: {reply.reason})"
        # the arm has waited out of view since this reply's frames: vision may use the frames after them
        ctl.request_vision(grasp_type, exclude_p_W(), cfg.retry_clearance_m, frames_after_ns=reply.newest_frame_stamp_ns + 1)


class GraspCandidate(NamedTuple):
    """A pose vision offered: the gripper at the top surface, how far the jaw tips may go below it,
    and whether they go down until they touch the bin floor (a thin part)."""

    X_WG: np.ndarray
    approach_depth_m: float
    to_support: bool = False


def alternatives(reply: VisionPose) -> list[GraspCandidate]:
    """The chosen pose, then the other valid poses of the same frames."""
    return [GraspCandidate(reply.X_WG, reply.approach_depth_m, reply.to_support)] + [
        GraspCandidate(h.X_WG, h.approach_depth_m, h.to_support) for h in reply.hypotheses
        if h.valid and np.linalg.norm(h.X_WG[:2, 3] - reply.X_WG[:2, 3]) > 1e-6
    ]


def grasp_depth_m(ctl: Controller, approach_depth_m: float, to_support: bool = False) -> float:
    """How far below the top surface the approach aims: short of d_a by the margin, or, for jaws
    that go down to the floor, ``support_press_m`` past it (the contact watch stops them on it)."""
    cfg = ctl.config
    g = ctl.arm.cell.gripper.geometry
    target = approach_depth_m + cfg.support_press_m if to_support else approach_depth_m - cfg.grasp_depth_margin_m
    return float(min(target, cfg.max_grasp_depth_m, g.finger_length_m - 0.005))


def measure_wrench(ctl: Controller, cycles: int, settle: bool = True) -> Generator[None, None, tuple[np.ndarray, np.ndarray, float]]:
    """Mean JR3 force (S, N) and torque (S, N m) over ``cycles`` cycles after settling (``settle``:
    ``settle_s`` at rest first), and the load's mass (kg) from them.

    The mass is the force along the JR3 accelerometer's mean specific force s = a - g, divided by
    |s|: f = m s for a rigid load moving with the sensor, so the arm's structure still ringing after
    a move (a few cm/s^2 at 10-20 Hz, not averaged out in 50 ms) does not read as weight. The JR3's
    force bias adds the same offset to every measurement in one orientation and cancels in a difference.
    Without a plausible accelerometer reading (|s| far from g) s is gravity from the arm model.
    """
    if settle:
        yield from wait_s(ctl, ctl.config.settle_s)
    f = np.zeros(3)
    tau = np.zeros(3)
    s = np.zeros(3)
    for _ in range(cycles):
        yield
        f += ctl.frame.force_S_n
        tau += ctl.frame.torque_S_nm
        s += ctl.frame.a_S_jr3_mps2
    f, tau, s = f / cycles, tau / cycles, s / cycles
    if abs(float(np.linalg.norm(s)) - GRAVITY_MPS2) > 2.0:
        # no plausible accelerometer reading (the arm is at rest: |s| = g): gravity from the arm model
        R_WS = ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3]
        s = R_WS.T @ np.array([0.0, 0.0, GRAVITY_MPS2])
    return f, tau, float(f @ s / float(s @ s))


def measure_load(ctl: Controller, cycles: int) -> Generator[None, None, tuple[np.ndarray, float]]:
    """Mean JR3 force (S, N) and the load's mass (kg): :func:`measure_wrench` without the torque."""
    f, _, m = yield from measure_wrench(ctl, cycles)
    return f, m


def com_offset_S(df_S_n: np.ndarray, dtau_S_nm: np.ndarray, min_force_n: float = 0.3) -> np.ndarray:
    """The held part's centre of mass (S, m), its component across the force: the part adds the
    wrench df, dtau = c x df at rest (the sensor holds it up), so c_perp = df x dtau / |df|^2. Zero
    when the added force is below min_force_n (the torque's noise would dominate)."""
    f2 = float(df_S_n @ df_S_n)
    if f2 < min_force_n * min_force_n:
        return np.zeros(3)
    return np.cross(df_S_n, dtau_S_nm) / f2


def drop_joints(ctl: Controller, index: int, c_S_m: np.ndarray, q_seed_rad: np.ndarray,
                max_shift_m: float = 0.10, height_m: float | None = None) -> np.ndarray:
    """Joint target of drop position ``index`` with the held part's centre of mass (c_S_m, in S)
    above the drop position instead of the gripper axis: a part held far from its centre (a rod by
    one end) then falls inside the drop-off, not onto its wall. The shift is limited to max_shift_m;
    an unreachable shifted pose falls back to the plain one. ``height_m``: see :func:`dropoff_pose`."""
    X = dropoff_pose(ctl, index, height_m)
    q0 = ctl.arm.ik_gripper(X, q_seed_rad)
    c_W = ctl.arm.X_WS(q0)[:3, :3] @ np.asarray(c_S_m, dtype=float)
    shift = c_W[:2]
    n = float(np.linalg.norm(shift))
    if n < 1e-4:
        return q0
    if n > max_shift_m:
        shift = shift * (max_shift_m / n)
    X[:2, 3] -= shift
    try:
        return ctl.arm.ik_gripper(X, q0)
    except RobotKinematicsError:
        return q0


def hang_below_jaws_m(c_S_m: np.ndarray) -> float:
    """How far (m) a held part may reach below the jaws: a part whose centre of mass lies |c| across
    the gripper axis (c_S_m, see :func:`com_offset_S`) is held about that far from its centre, and
    its far end lies about twice that from the jaws, which may hang down when it turns in them."""
    return 2.0 * float(np.linalg.norm(c_S_m))


def carry_height_m(wall_top_z_m: float, c_S_m: np.ndarray, clearance_m: float, max_hang_m: float) -> float:
    """Lowest TCP height (W z, m) at which a held part clears a wall whose top is at wall_top_z_m:
    its far end (:func:`hang_below_jaws_m`, at most max_hang_m) clearance_m above the wall."""
    return float(wall_top_z_m + clearance_m + min(hang_below_jaws_m(c_S_m), max_hang_m))


DROP_WALL_MARGIN_M = 0.04  # the gripper axis stays this far inside the drop-off's walls when it shifts a part


def release_height_m(ctl: Controller, c_S_m: np.ndarray) -> float:
    """TCP height above the drop-off floor at which a part held off its centre of mass is let go.

    Held by one end, it hangs up to about twice its centre's distance from the jaws below them;
    dropped from the usual height it lands on that end and topples, far enough to clear a wall.
    Lowered until that end is ``release_clearance_m`` above the floor, it only tips over. Never
    higher than the usual release height, never so low that the jaws reach the floor."""
    cfg = ctl.config
    reach_m = 2.0 * float(np.linalg.norm(c_S_m))
    return float(min(cfg.dropoff_height_m, reach_m + cfg.release_clearance_m))


def lowered_release(ctl: Controller, tare: Tare, p_drop_W: np.ndarray) -> Generator[None, None, str]:
    """Let go of a part held off its centre of mass: measure again at the drop pose where its centre
    now lies (it may have swung in the jaws since the depart), move the gripper so that centre is
    above the drop point (the gripper staying ``DROP_WALL_MARGIN_M`` inside the walls), lower it
    (see :func:`release_height_m`), open, and rise again so the next move clears the walls.
    Returns the descent's outcome."""
    cfg = ctl.config
    f, tau, _ = yield from measure_wrench(ctl, cfg.tare_cycles)
    c_S = com_offset_S(f - tare.force_S_n, tau - tare.torque_S_nm)
    X_top = ctl.arm.X_WG(ctl.setpoint.position_rad)
    c_W = ctl.arm.X_WS(ctl.setpoint.position_rad)[:3, :3] @ c_S
    box = ctl.arm.cell.dropoff
    half = 0.5 * np.asarray(box.inner_size_m, dtype=float) - DROP_WALL_MARGIN_M
    X_over = X_top.copy()
    X_over[:2, 3] = box.floor_centre_W[:2] + np.clip(p_drop_W[:2] - c_W[:2] - box.floor_centre_W[:2], -half, half)
    X_low = X_over.copy()
    X_low[2, 3] = box.floor_centre_W[2] + release_height_m(ctl, c_S)
    # The shift and the rise in joint space: the drop pose can lie near the arm's full reach, where
    # a straight Cartesian line asks the elbow for more than its acceleration limit.
    try:
        q_over = ctl.arm.ik_gripper(X_over, ctl.setpoint.position_rad)
    except RobotKinematicsError:
        q_over, X_over, X_low = ctl.setpoint.position_rad.copy(), X_top, X_top
    outcome = yield from move_joints(ctl, q_over)
    if X_low[2, 3] < X_over[2, 3] - 0.01:
        outcome = yield from move_linear(ctl, X_low, watch_contact_n=cfg.contact_force_n, f_ref_S_n=f)
    yield from grip(ctl, "open")
    yield from move_joints(ctl, q_over)
    return outcome


def carried_load(ctl: Controller, tare: Tare) -> Generator[None, None, tuple[float, np.ndarray]]:
    """Mass (kg) the wrist carries beyond the gripper alone (``tare``, measured at the pre-grasp with
    the approach axis down as over the drop-off, so the JR3's bias acts alike), and the mean JR3
    force (S, N), over ``tare_cycles`` cycles right after a release: no settling, the arm may ring
    as the load leaves, which :func:`measure_wrench` reads through the accelerometer. (The tare's
    force projected on gravity would not do: its mean still holds the ringing of the move before
    it, 10-25 g of the gripper.)"""
    f, _, mass_kg = yield from measure_wrench(ctl, ctl.config.tare_cycles, settle=False)
    return mass_kg - tare.mass_kg, f


def shed_part(ctl: Controller, tare: Tare, part_mass_kg: float) -> Generator[None, None, str]:
    """After the jaws opened over the drop-off: check from the wrist that the part (``part_mass_kg``
    measured after the depart) left, and if it did not (wedged between the open jaws, or a ring
    hooked on a finger) shed it: lower the gripper into the drop-off until the part touches down,
    close and open the jaws, and rise again. The wrist still carries it when it feels at least half
    its mass and at least ``stuck_min_mass_kg``: two measurements of the gripper alone differ by
    6.5 g (standard deviation, the arm's ringing after a move, JR3 drift), and an "empty" gripper
    must not end the run.

    Returns "" when the part left, "shed" when the shedding freed it, "stuck" when the wrist still
    carries it."""
    cfg = ctl.config
    threshold_kg = max(cfg.stuck_min_mass_kg, 0.5 * part_mass_kg)
    mass_kg, f_now = yield from carried_load(ctl, tare)
    if mass_kg < threshold_kg:
        return ""
    ctl.event("shed", "start", f"still carrying {1000 * mass_kg:.0f} g with the jaws open")
    X_top = ctl.arm.X_WG(ctl.setpoint.position_rad)
    X_low = X_top.copy()
    X_low[2, 3] = ctl.arm.cell.dropoff.floor_centre_W[2] + cfg.shed_height_m
    yield from move_linear(ctl, X_low, watch_contact_n=cfg.contact_force_n, f_ref_S_n=f_now)
    yield from grip(ctl, "close")
    yield from grip(ctl, "open")
    yield from move_linear(ctl, X_top)
    yield from wait_s(ctl, cfg.settle_s)
    mass_kg, _ = yield from carried_load(ctl, tare)
    stuck = mass_kg >= threshold_kg
    ctl.event("shed", "end", f"still carrying {1000 * mass_kg:.0f} g" if stuck else "")
    return "stuck" if stuck else "shed"


def arrival_height_m(dropoff_height_m: float, raised_m: float | None, start_height_m: float) -> float:
    """TCP height above the drop-off floor (m) at which a level transfer arrives: the usual drop
    height (or ``raised_m``, a height raised for a part hanging below the jaws), but never lower
    than the height it starts at (``start_height_m``, also above the drop-off floor)."""
    return float(max(dropoff_height_m if raised_m is None else raised_m, start_height_m))


def carry_height_over_m(ctl: Controller, box, c_S_m: np.ndarray) -> float:
    """:func:`carry_height_m` over the walls of ``box`` (the bin or the drop-off), with the
    controller's clearance and hang limit."""
    wall_top_z_m = box.floor_centre_W[2] + box.wall_height_m
    return carry_height_m(wall_top_z_m, c_S_m, ctl.config.wall_clearance_m, ctl.config.max_hang_m)


def lift_over_walls(ctl: Controller, c_S_m: np.ndarray) -> Generator[None, None, str]:
    """After the depart: rise straight up until the held part (centre of mass c_S_m across the
    gripper axis) clears the bin's walls however it hangs (:func:`carry_height_m`), if the depart
    ended lower; a height the arm cannot reach is given up ("unreachable")."""
    z = carry_height_over_m(ctl, ctl.arm.cell.bin, c_S_m)
    X = ctl.arm.X_WG(ctl.setpoint.position_rad)
    if X[2, 3] >= z - 1e-3:
        return "done"
    X[2, 3] = z
    try:
        ctl.arm.ik_gripper(X, ctl.setpoint.position_rad)
    except RobotKinematicsError:
        return "unreachable"
    return (yield from move_linear(ctl, X))


def depart_pose(ctl: Controller, X_WG_top: np.ndarray, approach_depth_m: float, to_support: bool = False) -> np.ndarray:
    """Where the depart ends: the pre-grasp pose, or higher, so that the part, however far below the
    jaws it reaches (at most to the bin floor), clears the bin's walls: a lift of at least the wall
    height plus ``wall_clearance_m`` above the grasp."""
    X = X_WG_top.copy()
    z_grasp = along_approach(X_WG_top, grasp_depth_m(ctl, approach_depth_m, to_support))[2, 3]
    X[2, 3] = max(X_WG_top[2, 3] + ctl.config.approach_clearance_m, z_grasp + ctl.arm.cell.bin.wall_height_m + ctl.config.wall_clearance_m)
    return X


def approach_note(X_WG: np.ndarray, to_support: bool) -> str:
    """How the jaws come down, for the attempt's event: tilted from the vertical, down to the floor."""
    tilt_deg = float(np.rad2deg(np.arccos(np.clip(-X_WG[2, 2], -1.0, 1.0))))
    return (f", tilted {tilt_deg:.0f} deg" if tilt_deg >= 1.0 else "") + (", jaws down to the floor" if to_support else "")


def along_approach(X_WG: np.ndarray, distance_m: float) -> np.ndarray:
    """X_WG moved ``distance_m`` along its approach axis z_G (negative: back along it). Vision's poses
    approach straight down, or tilted away from a wall (tilted.py)."""
    X = X_WG.copy()
    X[:3, 3] += distance_m * X_WG[:3, 2]
    return X


def depth_along_approach(X_WG_top: np.ndarray, X_WG: np.ndarray) -> float:
    """How far X_WG lies below X_WG_top along the latter's approach axis z_G (m)."""
    return float((X_WG[:3, 3] - X_WG_top[:3, 3]) @ X_WG_top[:3, 2])


def pick_poses(ctl: Controller, X_WG_top: np.ndarray, approach_depth_m: float, to_support: bool = False
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X_pre, X_grasp, q_pre) of a pick: pre-grasp and grasp poses, and the joints at the pre-grasp;
    raises RobotKinematicsError when the pre-grasp, grasp or depart pose, or the lines between them,
    cannot be reached."""
    X_pre = along_approach(X_WG_top, -ctl.config.approach_clearance_m)
    X_grasp = along_approach(X_WG_top, grasp_depth_m(ctl, approach_depth_m, to_support))
    q_pre = ctl.arm.ik_gripper(X_pre, ctl.setpoint.position_rad)
    q_grasp = ctl.arm.ik_gripper(X_grasp, q_pre)
    X_depart = depart_pose(ctl, X_WG_top, approach_depth_m, to_support)
    ctl.arm.ik_gripper(X_depart, q_pre)
    # the straight lines down and up, which a wrist at its limit could not follow half-way
    speed = ctl.config.linear_speed_mps  # the fastest either line goes (a gentle approach goes at half)
    ctl.arm.check_line(q_pre, X_grasp[:3, 3], speed)
    ctl.arm.check_line(q_grasp, X_depart[:3, 3], speed)
    return X_pre, X_grasp, q_pre


def unreachable(ctl: Controller, X_WG_top: np.ndarray, approach_depth_m: float, to_support: bool = False) -> str:
    """Why the pick's pre-grasp or grasp pose cannot be reached ("" if both can): checked before an
    attempt starts, so a pose the arm refuses costs no attempt and no motion."""
    try:
        pick_poses(ctl, X_WG_top, approach_depth_m, to_support)
    except RobotKinematicsError as exc:
        return str(exc)
    return ""


def contact_grasp_depth_m(ctl: Controller, X_WG_top: np.ndarray, to_support: bool = False) -> float | None:
    """Grasp depth below the top surface (m) after an approach stopped on contact, or None when the
    jaws would then reach less than ``contact_grasp_min_depth_m`` down (0: never grasp after a
    contact). The depth is where the contact was felt, less ``contact_backoff_m``, so the jaw no
    longer presses on what it touched when it closes (the arm stops a few mm further down). Jaws
    sent down to the floor beside a thin part (``to_support``) expect the contact: they back off
    ``support_backoff_m`` and need only ``support_grasp_min_depth_m``."""
    cfg = ctl.config
    if ctl.contact_X_WG is None:
        return None
    backoff_m, min_depth_m = (cfg.support_backoff_m, cfg.support_grasp_min_depth_m) if to_support else \
        (cfg.contact_backoff_m, cfg.contact_grasp_min_depth_m)
    if min_depth_m <= 0.0:
        return None
    depth_m = depth_along_approach(X_WG_top, ctl.contact_X_WG) - backoff_m
    return depth_m if depth_m >= min_depth_m else None


def pick(ctl: Controller, X_WG_top: np.ndarray, approach_depth_m: float, grasp_type: str = "outer", to_support: bool = False
         ) -> Generator[None, None, tuple[str, float, np.ndarray, Tare | None]]:
    """Approach along the pose's axis z_G, grasp, depart, and verify; returns (outcome, measured mass kg,
    the part's centre of mass across the gripper axis in S (m), see :func:`com_offset_S`, and the
    gripper alone measured at the pre-grasp (:class:`Tare`; None when the pose was unreachable)).
    ``to_support``: the jaws go down until they touch the floor beside a thin part, and close there."""
    cfg = ctl.config
    try:
        X_pre, X_grasp, q_pre = pick_poses(ctl, X_WG_top, approach_depth_m, to_support)
    except RobotKinematicsError as exc:
        ctl.event("approach", "instant", f"unreachable: {exc}")
        return "unreachable", 0.0, np.zeros(3), None
    ctl.event("approach", "start")
    yield from move_joints(ctl, q_pre)
    f_tare, tau_tare, m_tare = yield from measure_wrench(ctl, cfg.tare_cycles)
    tare = Tare(f_tare, tau_tare, m_tare)
    # jaws sent down onto the floor, or coming in tilted over a stretched arm: a contact is expected
    # low in the bin, where the vertical approach's hard brake exceeds joint 2's limits; slower, and
    # braking as the push does
    gentle = to_support or X_WG_top[2, 2] > -0.999
    outcome = yield from move_linear(ctl, X_grasp, watch_contact_n=cfg.contact_force_n, f_ref_S_n=f_tare,
                                     speed_scale=cfg.support_speed_scale if gentle else 1.0, brake_jerk_scale=1.0 if gentle else 4.0)
    depth_m = contact_grasp_depth_m(ctl, X_WG_top, to_support) if outcome == "contact" and grasp_type == "outer" else None
    if outcome == "contact" and depth_m is None:
        reached_m = depth_along_approach(X_WG_top, ctl.contact_X_WG) if ctl.contact_X_WG is not None else float("nan")
        ctl.event("approach", "end", f"contact {1000 * reached_m:.0f} mm below the top: too shallow to grasp")
        yield from move_linear(ctl, X_pre)
        return "collision", 0.0, np.zeros(3), tare
    if outcome == "contact":
        # the jaws already reach around the part: back off the contact and close there
        ctl.event("approach", "end", f"contact: grasping {1000 * depth_m:.0f} mm below the top")
        yield from move_linear(ctl, along_approach(X_WG_top, depth_m))
    else:
        ctl.event("approach", "end", outcome)
    ctl.event("grasp", "start")
    yield from grip(ctl, "close")
    g = ctl.arm.cell.gripper.geometry
    if grasp_type == "outer" and ctl.frame.gripper_width_m < g.gap_min_m + cfg.jaw_empty_margin_m:
        ctl.event("grasp", "end", "empty: jaws closed on nothing")
        yield from grip(ctl, "open")
        yield from move_linear(ctl, X_pre)
        return "empty", 0.0, np.zeros(3), tare
    ctl.event("grasp", "end", "closed")
    ctl.event("depart", "start")
    yield from move_linear(ctl, depart_pose(ctl, X_WG_top, approach_depth_m, to_support))
    f_held, tau_held, m_held = yield from measure_wrench(ctl, cfg.tare_cycles)
    mass_kg = m_held - m_tare
    c_S = com_offset_S(f_held - f_tare, tau_held - tau_tare)
    ctl.event("depart", "end", f"measured mass {mass_kg * 1000:.1f} g, centre of mass {1000 * float(np.linalg.norm(c_S)):.0f} mm off the axis")
    if mass_kg < cfg.min_part_mass_kg:
        yield from grip(ctl, "open")
        return "lost", mass_kg, np.zeros(3), tare
    return "held", mass_kg, c_S, tare


class FailureMemory:
    """Spots (world points) where grasps failed, kept across frames so a fresh frame does not send the
    arm back to a part that just failed (a part jammed in the pile fails the same way every time).

    A spot is excluded until ``memory_picks`` parts were placed after its last failure (the pile has
    changed around it by then), or for the rest of the run once it failed ``repeat_limit`` times.
    Failures within ``radius_m`` (x-y) of a remembered spot count for that spot.
    """

    def __init__(self, radius_m: float, memory_picks: int, repeat_limit: int):
        self.radius_m = radius_m
        self.memory_picks = memory_picks
        self.repeat_limit = repeat_limit
        self.placed = 0
        self._spots: list[list] = []  # [p_W (3,), failures, placed count at the last failure]

    def fail(self, p_W: np.ndarray) -> None:
        for spot in self._spots:
            if np.hypot(*(spot[0][:2] - p_W[:2])) <= self.radius_m:
                spot[0], spot[1], spot[2] = np.array(p_W, dtype=float), spot[1] + 1, self.placed
                return
        self._spots.append([np.array(p_W, dtype=float), 1, self.placed])

    def place(self) -> None:
        self.placed += 1

    def excluded(self) -> list[np.ndarray]:
        """The spots no pose may be chosen near now."""
        return [p for p, n, at in self._spots if n >= self.repeat_limit or self.placed - at < self.memory_picks]


def unknown_objects(ctl: Controller) -> Generator[None, None, str]:
    cfg = ctl.config
    grasp_type = "outer"
    q_drop = ctl.arm.ik_gripper(dropoff_pose(ctl), ctl.setpoint.position_rad)
    q_drops = [ctl.arm.ik_gripper(dropoff_pose(ctl, i), q_drop) for i in range(len(DROP_PATTERN))]
    drops = 0
    ctl.event("run", "start", "sequential" if cfg.sequential else "pipelined")
    yield from grip(ctl, "open")
    yield from move_joints(ctl, q_drop)
    ctl.request_vision(grasp_type)
    # failed attempts (and refused poses) since the last placement, and vision's replies without a
    # pose since its last pose: either run reaching max_consecutive_failures ends the run
    attempts = failures_in_row = no_pose_in_row = 0
    reply: VisionPose | None = None
    candidates: list = []
    failed_at: list[np.ndarray] = []  # failed grasps of the current frame set
    memory = FailureMemory(cfg.retry_clearance_m, cfg.failure_memory_picks, cfg.failure_repeat_limit)
    early: VisionPose | None = None  # the next pose's reply, taken while the arm was still busy
    pushed_W: list[np.ndarray] = []  # the parts pushed since vision's last pose
    while True:
        if not candidates:
            reply, no_pose_in_row, stop = yield from wait_for_pose(ctl, grasp_type, no_pose_in_row, memory.excluded, first=early)
            early = None
            if (yield from push_when_stuck(ctl, stop, reply, pushed_W, q_drop)):
                no_pose_in_row = 0
                ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m)
                continue
            if stop:
                return stop + (f" after {len(pushed_W)} pushes" if pushed_W else "")
            pushed_W = []
            candidates = alternatives(reply)
            failed_at = []
        X_WG, d_a, to_support = candidates.pop(0)
        why = unreachable(ctl, X_WG, d_a, to_support)
        if why:
            # refused before any motion: no grasp was tried, so no attempt; the spot is remembered so
            # the next frame does not offer it again, and a run of refusals still ends the run
            ctl.event("skip", "instant", f"unreachable pose x={X_WG[0, 3]:.3f} y={X_WG[1, 3]:.3f}: {why}")
            ctl.count("unreachable_poses")
            memory.fail(X_WG[:3, 3])
            failed_at.append(X_WG[:3, 3].copy())
            failures_in_row += 1
            if failures_in_row >= cfg.max_consecutive_failures:
                return f"stopped after {failures_in_row} failed attempts in a row"
            if not candidates:
                yield from move_joints(ctl, q_drop)
                ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m)
            continue
        attempts += 1
        ctl.event("attempt", "start", f"attempt {attempts} at x={X_WG[0, 3]:.3f} y={X_WG[1, 3]:.3f} z={X_WG[2, 3]:.3f} m"
                                      + approach_note(X_WG, to_support))
        outcome, mass_kg, c_S, tare = yield from pick(ctl, X_WG, d_a, grasp_type, to_support)
        if outcome == "held":  # for the view: the part's frame at the centre of mass the wrist measured, axes of S
            ctl.estimate_held_part(inv_X(ctl.arm.cell.X_SG) @ make_X(np.eye(3), c_S))
        if outcome != "held":
            ctl.event("attempt", "end", f"failed: {outcome}")
            failures_in_row += 1
            failed_at.append(X_WG[:3, 3].copy())
            memory.fail(X_WG[:3, 3])
            # next-best hypothesis of the same frame if it lies clear of every failed one
            candidates = [c for c in candidates if min(np.linalg.norm(c.X_WG[:2, 3] - p[:2]) for p in failed_at) > cfg.retry_clearance_m]
            if failures_in_row >= cfg.max_consecutive_failures:
                return f"stopped after {failures_in_row} failed attempts in a row"
            if cfg.max_attempts and attempts >= cfg.max_attempts:
                return "attempts used up"
            if not candidates:
                yield from move_joints(ctl, q_drop)
                ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m)
            continue
        candidates = []
        requested = False
        early_no_pose = 0  # replies without a pose taken during this transfer (each asked again)

        def pipeline_vision() -> bool:
            """Every cycle of the transfer (pipelined): ask for the next pose once the arm has left
            the camera's view; a reply that takes effect before the transfer ends is kept for after
            the place, and one without a pose asks again at once (Kinect noise at a threshold often
            passes on the next frames), so the robot does not stop to find that out."""
            nonlocal requested, early, early_no_pose
            if cfg.sequential:
                return False
            if not requested:
                if not ctl.view.arm_occludes_bin(ctl.setpoint.position_rad):
                    requested = True
                    ctl.event("vision_request", "instant", "arm out of view")
                    ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m)
                return False
            reply = ctl.vision.take(ctl.now_ns) if early is None else None
            if reply is None:
                return False
            if reply.status in ("pose", "bin empty") or early_no_pose + 1 >= cfg.max_consecutive_failures:
                early = reply
            else:
                early_no_pose += 1
                ctl.event("vision_request", "instant", f"{reply.status} while the arm is busy: asking again")
                # the arm has stayed out of view since: the frames after this reply's will do
                ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m,
                                   frames_after_ns=reply.newest_frame_stamp_ns + 1)
            return False

        # A part held far from its centre of mass swings in the jaws and, dropped, lands on its far
        # end and topples, often over a wall: it is placed instead (lowered_release).
        pull_nm = mass_kg * GRAVITY_MPS2 * float(np.linalg.norm(c_S))
        off_centre = pull_nm > cfg.off_centre_torque_nm
        ctl.event("transfer", "start", f"held {mass_kg * 1000:.1f} g" + (f", off its centre: pulls {pull_nm:.2f} N m about the jaws" if off_centre else ""))
        k = drops % len(q_drops)
        drop_height_m = None
        if cfg.carry_over_walls:
            # a part held far from its centre hangs lower than it lay: raise it over the bin's walls
            # first, and arrive over the drop-off high enough to clear its walls too
            yield from lift_over_walls(ctl, c_S)
            box = ctl.arm.cell.dropoff
            z_drop = carry_height_over_m(ctl, box, c_S)
            if z_drop > box.floor_centre_W[2] + cfg.dropoff_height_m:
                drop_height_m = float(z_drop - box.floor_centre_W[2])
                off_centre = True  # it is lowered before it is let go
        if cfg.level_transfer:
            # the joint motion descends as it crosses the bin's wall: arriving no lower than it
            # starts, the part keeps the depart's clearance over the wall (and is let go from there)
            z_now = float(ctl.arm.X_WG(ctl.setpoint.position_rad)[2, 3]) - float(ctl.arm.cell.dropoff.floor_centre_W[2])
            drop_height_m = arrival_height_m(cfg.dropoff_height_m, drop_height_m, z_now)
        try:
            q_target = drop_joints(ctl, k, c_S, q_drops[k], height_m=drop_height_m)
        except RobotKinematicsError:
            q_target = drop_joints(ctl, k, c_S, q_drops[k])
        ctl.publish_place_pose(ctl.arm.X_WG(q_target))
        yield from move_joints(ctl, q_target, abort=pipeline_vision)
        drops += 1
        dropped = ctl.frame.gripper_width_m < ctl.arm.cell.gripper.geometry.gap_min_m + cfg.jaw_empty_margin_m
        ctl.event("transfer", "end", "slipped: jaws closed on nothing" if dropped else "")
        # the release ends when the wrist says the part has left (shed_part), not when the jaws open
        if off_centre and not dropped:
            ctl.event("release", "start", "lowered, centre of mass over the drop point")
            outcome = yield from lowered_release(ctl, tare, dropoff_pose(ctl, k)[:3, 3])
            shed = yield from shed_part(ctl, tare, mass_kg)
            ctl.event("release", "end", "; ".join(d for d in ("" if outcome == "done" else f"descent stopped: {outcome}", shed) if d))
        else:
            ctl.event("release", "start")
            yield from grip(ctl, "open")
            shed = "" if dropped else (yield from shed_part(ctl, tare, mass_kg))
            ctl.event("release", "end", shed)
        if shed == "stuck":
            ctl.event("attempt", "end", "failed: stuck in the gripper")
            return "a part is stuck in the gripper"
        ctl.event("attempt", "end", "failed: slipped" if dropped else "placed")
        failures_in_row = failures_in_row + 1 if dropped else 0
        # the replies without a pose during the transfer count on (unless the slip changed the scene)
        no_pose_in_row = 0 if dropped else early_no_pose
        if dropped:
            # the pose asked for during the transfer may lie on the part that just slipped: ask again
            early = None
            memory.fail(X_WG[:3, 3])
            ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m)
        else:
            memory.place()
            if not requested:
                ctl.request_vision(grasp_type, memory.excluded(), cfg.retry_clearance_m)
        if failures_in_row >= cfg.max_consecutive_failures:
            return f"stopped after {failures_in_row} failed attempts in a row"
        if cfg.max_attempts and attempts >= cfg.max_attempts:
            return "attempts used up"
