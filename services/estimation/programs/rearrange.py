"""When no pose passes, change the pile, not the verdict: a push with the closed jaws.

Vision's replies without a pose still say where its candidates lay (the surface point under each
correlation maximum) and why each failed: most often the jaws' footprint landed on a neighbour or a
wall. The push goes for the most prominent of them (another one than the last push's, if there is
one): the closed jaws come down on it, stop on the contact and, pressing on it, drag it away from
the other candidates (spreading the heap), or towards the bin's centre when it lies near a wall. A
force watch stops the sweep on a part that does not give. Then the arm leaves the camera's view and
vision looks again. (Coming down beside the part instead, ``lead_m`` behind it, lands on the
neighbour it touches: measured worse, see ``ControllerConfig.max_rearrangements_in_row``.)

``plan_push`` is a function of points; ``push`` runs it on the arm.
"""
from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from binpick.cell.cell import OpenBox
from binpick.robot.errors import RobotKinematicsError
from services.estimation.controller import Controller
from services.estimation.primitives import grip, measure_force, move_joints, move_linear

Cycles = Generator[None, None, str]


@dataclass(frozen=True)
class PushPlan:
    target_W: np.ndarray     # the candidate pushed: its surface point (m)
    start_W: np.ndarray      # TCP where the sweep starts, at sweep height (m)
    direction_W: np.ndarray  # unit vector in the floor plane
    length_m: float

    @property
    def end_W(self) -> np.ndarray:
        return self.start_W + self.length_m * self.direction_W


def _unit_xy(v: np.ndarray) -> np.ndarray | None:
    v = np.array([v[0], v[1], 0.0])
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def distance_to_wall_m(box: OpenBox, p_W: np.ndarray) -> float:
    """Distance (x-y) from p_W to the nearest inner wall of ``box`` (negative outside it)."""
    d = 0.5 * box.inner_size_m[:2] - np.abs(np.asarray(p_W, dtype=float)[:2] - box.floor_centre_W[:2])
    return float(d.min())


def _sweep(target: np.ndarray, direction: np.ndarray, centre: np.ndarray, half: np.ndarray, lead_m: float,
           length_m: float) -> tuple[np.ndarray, float]:
    """Start (``lead_m`` behind the target, kept ``half`` from the centre) and the longest sweep up
    to ``length_m`` from it along direction that stays within ``half`` of the centre."""
    start = target - lead_m * direction
    start[:2] = centre[:2] + np.clip(start[:2] - centre[:2], -half, half)
    room = np.inf
    for axis in range(2):
        if abs(direction[axis]) > 1e-9:
            bound = centre[axis] + np.sign(direction[axis]) * half[axis]
            room = min(room, (bound - start[axis]) / direction[axis])
    return start, float(min(length_m, max(room, 0.0)))


# a candidate this close to a part pushed since vision's last pose counts as that part
AVOID_RADIUS_M = 0.03


def far_from(points_W: np.ndarray, avoid_W: list[np.ndarray], radius_m: float = AVOID_RADIUS_M) -> np.ndarray:
    """Which of ``points_W`` (N, 3) lie farther than ``radius_m`` in xy from every point of ``avoid_W``."""
    points_W = np.asarray(points_W, dtype=float).reshape(-1, 3)
    fresh = np.ones(len(points_W), dtype=bool)
    for p in avoid_W:
        fresh &= np.hypot(*(points_W[:, :2] - np.asarray(p)[:2]).T) > radius_m
    return fresh


def plan_push(points_W: np.ndarray, scores: np.ndarray, box: OpenBox, jaw_reach_m: float,
              lead_m: float = 0.0, length_m: float = 0.07, depth_m: float = 0.02,
              floor_clearance_m: float = 0.008, wall_zone_m: float = 0.06,
              avoid_W: list[np.ndarray] = (), avoid_radius_m: float = AVOID_RADIUS_M, min_length_m: float = 0.0) -> PushPlan | None:
    """The push through the highest-scoring candidate (the most prominent part; points (N, 3), W)
    that lies farther than ``avoid_radius_m`` from every point of ``avoid_W`` (the parts pushed
    since vision's last pose: a second push elsewhere), or the highest of all when none does.

    Direction: away from the other candidates' mean, blended towards the bin's centre as the target
    nears a wall (within ``wall_zone_m``); the jaws touch down ``lead_m`` behind the target and sweep
    ``length_m``, at ``depth_m`` below its surface but ``floor_clearance_m`` above the floor. Start
    and end stay ``jaw_reach_m`` (the closed jaws' half-extent) plus 5 mm inside the walls, the
    sweep shortened if need be, and turned towards the bin's centre when that leaves it shorter than
    ``min_length_m`` (0: never); None when no candidate lies in the bin."""
    points_W = np.asarray(points_W, dtype=float).reshape(-1, 3)
    scores = np.asarray(scores, dtype=float).reshape(-1)
    inside = np.array([box.contains_xy(p) for p in points_W], dtype=bool)
    if not inside.any():
        return None
    fresh = inside & far_from(points_W, avoid_W, avoid_radius_m)
    pick = fresh if fresh.any() else inside
    k = int(np.argmax(np.where(pick, scores, -np.inf)))
    target = points_W[k]
    centre = np.asarray(box.floor_centre_W, dtype=float)
    others = points_W[inside & (np.arange(len(points_W)) != k)]
    to_centre = _unit_xy(centre - target)
    spread = _unit_xy(target - others.mean(axis=0)) if len(others) else None
    near_wall = float(np.clip(1.0 - distance_to_wall_m(box, target) / wall_zone_m, 0.0, 1.0))
    if spread is None:
        direction = to_centre
    elif to_centre is None:
        direction = spread
    else:
        direction = _unit_xy((1.0 - near_wall) * spread + near_wall * to_centre)
    if direction is None:
        direction = to_centre if to_centre is not None else np.array([1.0, 0.0, 0.0])
    margin = jaw_reach_m + 0.005
    half = 0.5 * box.inner_size_m[:2] - margin
    start, length = _sweep(target, direction, centre, half, lead_m, length_m)
    if length < min_length_m and to_centre is not None:
        # no room that way (a part by a wall pushed towards it): towards the centre instead
        start_c, length_c = _sweep(target, to_centre, centre, half, lead_m, length_m)
        if length_c > length:
            start, length, direction = start_c, length_c, to_centre
    start[2] = max(float(target[2]) - depth_m, float(centre[2]) + floor_clearance_m)
    return PushPlan(target.copy(), start, direction, length)


def push_orientation(direction_W: np.ndarray, R_now: np.ndarray) -> np.ndarray:
    """R_WG with the approach axis down and the jaws' closing axis (x_G) along the push, so a jaw's
    broad face leads; of the two such (x_G = +-direction), the one nearer the wrist's current yaw."""
    z = np.array([0.0, 0.0, -1.0])
    best = None
    for sign in (1.0, -1.0):
        x = sign * np.asarray(direction_W, dtype=float)
        R = np.column_stack([x, np.cross(z, x), z])
        turn = float(np.arccos(np.clip((np.trace(R_now.T @ R) - 1.0) / 2.0, -1.0, 1.0)))
        if best is None or turn < best[0]:
            best = (turn, R)
    return best[1]


def push(ctl: Controller, plan: PushPlan, q_out_rad: np.ndarray, clearance_m: float,
         force_n: float, speed_scale: float, backoff_m: float) -> Cycles:
    """Run ``plan``: close the jaws, come down at its start (stopping on contact), sweep (stopping
    when the wrist feels more than ``force_n``), rise and open, then move to ``q_out_rad`` (out of the
    camera's view). Returns "pushed", "pushed: stopped by a part" or "unreachable"."""
    cfg = ctl.config
    X_down = np.eye(4)
    X_down[:3, :3] = push_orientation(plan.direction_W, ctl.arm.X_WG(ctl.setpoint.position_rad)[:3, :3])
    X_down[:3, 3] = plan.start_W
    X_pre = X_down.copy()
    X_pre[2, 3] = max(plan.target_W[2], plan.start_W[2]) + clearance_m
    X_end = X_down.copy()
    X_end[:3, 3] = plan.end_W
    try:
        q_pre = ctl.arm.ik_gripper(X_pre, ctl.setpoint.position_rad)
        q_down = ctl.arm.ik_gripper(X_down, q_pre)
        ctl.arm.ik_gripper(X_end, q_pre)
        # the lines down and along the sweep (a wrist at its limit faulted the drives half-way)
        speed = ctl.config.linear_speed_mps * speed_scale
        ctl.arm.check_line(q_pre, X_down[:3, 3], speed)
        ctl.arm.check_line(q_down, X_end[:3, 3], speed)
    except RobotKinematicsError as exc:
        ctl.event("rearrange", "instant", f"push unreachable: {exc}")
        return "unreachable"
    ctl.event("rearrange", "start", f"push at x={plan.target_W[0]:.3f} y={plan.target_W[1]:.3f} m towards "
                                    f"({plan.direction_W[0]:+.2f}, {plan.direction_W[1]:+.2f}), {1000 * plan.length_m:.0f} mm")
    ctl.count("rearrangements")
    yield from grip(ctl, "close")
    yield from move_joints(ctl, q_pre)
    f_tare = yield from measure_force(ctl, cfg.tare_cycles)
    # slowly, and braking gently on the contact: the jaws are meant to land on the part, low over
    # the floor, where the arm is stretched and a hard brake exceeds joint 2's jerk limit
    landed = yield from move_linear(ctl, X_down, watch_contact_n=cfg.contact_force_n, f_ref_S_n=f_tare,
                                    speed_scale=speed_scale, brake_jerk_scale=1.0)
    if landed == "contact":
        # the jaws came down on a part: sweep from ``backoff_m`` above where it was felt (0: pressing
        # on it as hard as the contact watch allowed, so that it is dragged along)
        X_sweep = ctl.arm.X_WG(ctl.setpoint.position_rad)
        X_sweep[2, 3] = ctl.contact_X_WG[2, 3] + backoff_m
        yield from move_linear(ctl, X_sweep)
        X_end[2, 3] = X_sweep[2, 3]
    swept = yield from move_linear(ctl, X_end, watch_contact_n=force_n, f_ref_S_n=f_tare, speed_scale=speed_scale,
                                   brake_jerk_scale=1.0)
    X_up = ctl.arm.X_WG(ctl.setpoint.position_rad)
    X_up[2, 3] = X_pre[2, 3]
    yield from move_linear(ctl, X_up)
    yield from grip(ctl, "open")
    yield from move_joints(ctl, q_out_rad)
    outcome = "pushed: stopped by a part" if swept == "contact" else "pushed"
    ctl.event("rearrange", "end", outcome + (" (landed on a part)" if landed == "contact" else ""))
    return outcome
