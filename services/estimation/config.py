"""Settings of the real-time controller; defaults here, overrides from a JSON file or --set."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from binpick import config as binpick_config


@dataclass(frozen=True)
class ControllerConfig:
    dt_s: float = 0.002                     # control cycle
    limit_scale: float = 0.6                # share of the arm's rate limits used for free motion
    approach_clearance_m: float = 0.10      # pre-grasp height above the grasp point
    linear_speed_mps: float = 0.25          # approach / depart along the optical axis
    linear_acceleration_mps2: float = 1.5
    linear_jerk_mps3: float = 15.0
    grasp_depth_margin_m: float = 0.004     # stay this far above the approach depth d_a
    max_grasp_depth_m: float = 0.040        # never descend more than this below the top surface
    contact_force_n: float = 12.0           # unexpected contact during the approach
    # outer grasps: a contact felt this far below the top (less the back-off) is grasped there
    # (vision's min overlap); 0: a contact is a failed attempt. Three 130-attempt runs (all_mixed
    # seeds 0..): of 5 contacts grasped so, 3 placed, 2 thin metal blanks read empty
    contact_grasp_min_depth_m: float = 0.008
    contact_backoff_m: float = 0.002        # rise after such a contact before closing
    # thin parts (vision's to_support poses): the jaws aim this far below the floor beside the part,
    # the contact watch stops them on it, they rise support_backoff_m and close if they still reach
    # support_grasp_min_depth_m below the part's top
    support_press_m: float = 0.006
    support_backoff_m: float = 0.001
    support_grasp_min_depth_m: float = 0.003
    support_speed_scale: float = 0.5        # share of linear_speed_mps for such approaches, and tilted ones
    tare_cycles: int = 25                   # wrench averaged at rest before the approach
    min_part_mass_kg: float = 0.004         # a grasp holding less than this failed
    jaw_empty_margin_m: float = 0.0005      # jaws closer than gap_min + this hold nothing (outer grasp; closed on nothing they read 3.94 mm, a 4 mm L-bracket leg 4.1-4.9 mm)
    gripper_timeout_s: float = 0.6
    settle_s: float = 0.06                  # rest before a weight measurement
    dropoff_height_m: float = 0.22          # release height above the drop-off floor
    off_centre_torque_nm: float = 0.15      # a part pulling this hard about the jaws (m g |c|) is placed, not dropped
    stuck_min_mass_kg: float = 0.03         # after the release the wrist must carry at least this (and half the part) for the part to count as still held
    # after the depart, a part held off its centre of mass (hanging up to 2 |c| below the jaws, at
    # most max_hang_m) is lifted over the bin's walls and arrives high enough over the drop-off's
    # (programs/unknown_objects.carry_height_m); False: the depart's height and the drop pose.
    # With level_transfer, the transfer arrives no lower than it starts. 130 attempts each, all_mixed
    # seeds 0.. and 40.. (diagnosis runs): both off 121 + 121 of 260 (10 failures in the transfer or
    # release: held parts, rods most, sweeping the bin's wall as the transfer descended); carry
    # alone 123 + 119; both on 122 + 124 (1 such failure; rods 63/73 -> 61/66)
    carry_over_walls: bool = True
    max_hang_m: float = 0.20
    # the depart lifts the grasp by the bin's wall height plus this (the part's lowest point may lie
    # on the bin floor); the transfer's joint motion descends towards the drop pose as it crosses
    # the wall, and a part that turned or slid in the jaws hangs lower than it lay
    wall_clearance_m: float = 0.02
    # the transfer arrives over the drop-off no lower than it started (the joint motion otherwise
    # descends towards the drop pose while it crosses the bin's wall); False: at dropoff_height_m
    level_transfer: bool = True
    shed_height_m: float = 0.03             # a part still carried after the release is lowered until the TCP is this high above the drop-off floor (or it touches down)
    release_clearance_m: float = 0.03       # such a part is lowered until its far end is about this high
    retry_clearance_m: float = 0.05         # a next-best hypothesis must lie this far from a failed one
    failure_memory_picks: int = 3           # a failed spot stays excluded from fresh frames until this many placements
    failure_repeat_limit: int = 2           # a spot that failed this often stays excluded for the rest of the run
    vision_frames: int = 3                  # n of the paper's n-frame averaging
    vision_latency_ms: float = 50.0         # lockstep: modelled compute time of a pose (p99 of `binpick bench vision --source emulator --seeds 3`, total: 49.9 ms with the angle search)
    vision_timeout_s: float = 2.0           # sim time without a reply before asking again
    max_consecutive_failures: int = 4       # then the run stops: the pile cannot be grasped
    # when that many replies in a row had no pose, push the pile (programs/rearrange.py) and look
    # again, up to this many pushes without a pose in between; 0: the run ends there. Ten all_mixed
    # piles of 12 (seeds 0-9, lockstep, 118 parts): no push 29 placed of 30 attempts, 86 parts left;
    # push from behind (lead 3 cm) 34/36, 80 left; dragged from on top (lead 0, pressing, 30 N)
    # 38/42, 77 left; the same, a second push for another part 39/43, 76 left; with 4 pushes 40/44, 75 left.
    # After the perturbed emulator and the gentle brake (same seeds, 119 parts): no push 22/24, 97 left; push 31/34, 88 left
    max_rearrangements_in_row: int = 2
    push_lead_m: float = 0.0                # the jaws come down this far behind the pushed part (0: on it, and drag it)
    push_backoff_m: float = 0.0             # after landing on a part, sweep this far above where it was felt (0: pressing on it)
    push_length_m: float = 0.07             # sweep length
    push_depth_m: float = 0.02              # sweep this far below the part's surface (above the floor)
    push_force_n: float = 30.0              # the sweep stops when the wrist feels this much (landing pressed with up to contact_force_n)
    push_speed_scale: float = 0.4           # share of linear_speed_mps for the sweep
    push_elsewhere: bool = True             # a second push in a row goes for another part than the first
    max_attempts: int = 0                   # 0: until the bin is empty
    sequential: bool = False                # baseline: vision only after the place motion, robot waits
    # Known parts, inner grasps (programs/known_parts.py); unused by the unknown-object program.
    known_part: str = "piston_rod"          # CAD file config/parts/<name>.json and <name>_reference.json
    # Rods lie on each other in a pile: most replies have no bore lying flat. Push up to this many
    # times in a row (the unknown-object cycle: max_rearrangements_in_row), the rods whose face around
    # the bore vision found tilted first (knocked flat), each sweep at least this long (turned towards
    # the bin's centre when a wall leaves less). Fields named known_part_* are read by this program
    # only: the unknown-object experiments leave them out of their configuration hash.
    known_part_rearrangements_in_row: int = 6
    known_part_push_min_length_m: float = 0.04
    inner_grasp_depth_m: float = 0.012      # jaw tips below the hole's top edge (the feeder's 6 mm pins fit below them in the 20 mm bore)
    depart_above_walls_m: float = 0.15      # inner grasp: depart until the TCP is this far above the bin's walls
    regrasp_angle_deg: float = 20.0         # grasp again aligned with the part when its COM lies further off x_G (90: never)
    regrasp_lift_m: float = 0.003           # lift for the static torque that says where the COM lies
    rest_cycles: int = 50                   # gripper-alone samples at rest before the grasp (JR3 offset)
    excitation: bool = True                 # sinusoids on the hand joints during the transfer
    excitation_amplitude_rad: float = 0.1   # known_part/excitation_choice.make_excitation: the chosen candidate
    excitation_base_frequency_hz: float = 0.7
    excitation_ramp_s: float = 0.4
    stop_confidence: float = 0.95           # threshold = 2 chi2_4(confidence) on J_KL, unless the reference file has one
    stop_rule: bool = True                  # False: never switch (dedicated estimation runs for the reference)
    refine_inner_grasp: bool = False        # the inner grasp's constrained fit after Eq. 6 (known_part/inner_grasp_fit.py)
    stop_min_cycles: int = 250              # estimation cycles before the stop rule may fire
    estimation_step_s: float = 1.5          # another estimation step at the pre-place pose (Fig. 6)
    max_estimation_steps: int = 2           # then the part goes to the reject place (drop-off bin)
    place_clearance_m: float = 0.10         # pre-place height of the TCP above its place pose
    place_settle_s: float = 0.4             # rest at the pre-place pose before the descent
    place_speed_scale: float = 0.4          # descent onto the pins at this share of linear_speed_mps
    place_drop_m: float = 0.001             # release this far above the seated pose

    @classmethod
    def load(cls, path: str | None = None, overrides: list[str] | tuple[str, ...] = ()) -> "ControllerConfig":
        values = binpick_config.merged(asdict(cls()), path, overrides)
        types = {f.name: f.type for f in fields(cls)}
        for name, value in values.items():
            if types[name] in ("float",) and isinstance(value, int):
                values[name] = float(value)
        return cls(**values)
