"""An experiment's configuration hash covers everything that shapes its figures: settings files,
and the models the services build (the arm's stiffness and sag compensation, vision's parameters)."""
from __future__ import annotations

import dataclasses

import numpy as np

import experiments.frozen as frozen
from experiments.frozen import freeze, service_models
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import VisionParams


def test_the_hash_moves_with_the_arm_model_and_the_vision_parameters(monkeypatch):
    base = service_models()
    _, digest = freeze(experiment="x", **base)
    assert freeze(experiment="x", **service_models())[1] == digest  # repeatable

    stiffer = dict(base, arm=dict(base["arm"], params=dataclasses.replace(
        base["arm"]["params"], joint_stiffness_nm_per_rad=tuple(2 * k for k in base["arm"]["params"].joint_stiffness_nm_per_rad))))
    rigid = dict(base, arm=dict(base["arm"], compensate_deflection=False))
    wider = dict(base, vision=dataclasses.replace(base["vision"], centre_slack_m=base["vision"].centre_slack_m + 0.01))
    digests = {freeze(experiment="x", **m)[1] for m in (stiffer, rigid, wider)}
    assert digest not in digests and len(digests) == 3


def test_an_inner_grasp_parameter_moves_only_the_hashes_of_experiments_that_ask_for_inner_grasps(monkeypatch):
    import services.vision.algorithm.params as params

    def digests():
        return freeze(**service_models())[1], freeze(**service_models(inner_grasps=False))[1]

    both, outer_only = digests()
    monkeypatch.setattr(params, "service_params", lambda grasp=GraspType.OUTER, seed=0: dataclasses.replace(
        VisionParams(grasp=grasp, seed=seed, max_valid_poses=params.SERVICE_VALID_POSES), inner_roundness_max_m=0.02))
    moved_both, moved_outer_only = digests()
    assert moved_both != both and moved_outer_only == outer_only
    monkeypatch.setattr(params, "service_params", lambda grasp=GraspType.OUTER, seed=0: dataclasses.replace(
        VisionParams(grasp=grasp, seed=seed, max_valid_poses=params.SERVICE_VALID_POSES), centre_slack_m=0.05))
    assert digests()[1] != outer_only


def test_outer_grasps_never_read_the_inner_grasp_parameters():
    """What lets the outer-only experiments leave INNER_ONLY_FIELDS out of their hash: every one of
    them set to another value leaves an outer estimate the same, hypothesis for hypothesis."""
    from services.vision.algorithm.params import INNER_ONLY_FIELDS, service_params
    from services.vision.algorithm.pipeline import GripperPoseEstimator
    from binpick.cell.gripper import load_gripper
    from services.vision.synthetic import Box, Cylinder, default_cell
    from tests.vision.helpers import kinect_frames, scene_depth

    cell, wall_h = default_cell()
    parts = [Box(0.0, -0.04, 0.0, 0.16, 0.04, 0.02), Box(0.05, 0.06, 0.0, 0.05, 0.03, 0.03),
             Cylinder(-0.07, 0.05, 0.02, 0.04, inner_radius_m=0.01)]
    frames = kinect_frames(cell, scene_depth(cell, wall_h, parts)[0], seed=3)
    production = service_params()
    assert INNER_ONLY_FIELDS
    # each at a value that would change an inner grasp's every decision (walls and rims 0.1 mm)
    other = {f: (not getattr(production, f)) if isinstance(getattr(production, f), bool) else 1e-4 for f in INNER_ONLY_FIELDS}

    def estimate(params):
        res = GripperPoseEstimator(cell, load_gripper("parallel_jaw"), params).compute(frames)
        return [(h.valid, h.reason, None if h.pose is None else np.round(h.pose.X_WG, 9).tolist()) for h in res.hypotheses]

    told = estimate(production)
    assert any(v for v, _, _ in told)  # a scene with outer poses to compare
    assert estimate(dataclasses.replace(production, **other)) == told


def test_enums_are_frozen_by_value():
    config, _ = freeze(vision=VisionParams(grasp=GraspType.INNER))
    assert config["vision"]["grasp"] == GraspType.INNER.value
    assert frozen._jsonable(GraspType.OUTER) == GraspType.OUTER.value


def test_the_known_part_fields_move_only_the_known_part_hash():
    """The unknown-object and clutter experiments leave out the controller fields named
    known_part_*, which only the known-part program reads (its module is the only one that names
    them: no other module of the controller reads an attribute so named)."""
    import pathlib
    import re

    import experiments.piston_rods as piston_rods
    import experiments.unknown_objects as unknown_objects

    def digests(extra: list[str]) -> tuple[str, str]:
        u = unknown_objects.build_parser().parse_args(["--attempts", "10", *extra])
        k = piston_rods.build_parser().parse_args(["--picks", "2", *extra])
        return freeze(**unknown_objects.config_parts(u))[1], freeze(**piston_rods.config_parts(k))[1]

    u0, k0 = digests([])
    u1, k1 = digests(["--set", "known_part_rearrangements_in_row=3"])
    assert u1 == u0 and k1 != k0
    assert digests(["--set", "max_rearrangements_in_row=3"])[0] != u0
    estimation = pathlib.Path(frozen.REPO) / "services" / "estimation"
    readers = {p.name for p in estimation.rglob("*.py") if re.search(r"\.known_part_\w+", p.read_text())}
    assert readers == {"known_parts.py"}, readers


def test_the_cell_benchmarks_leave_out_what_only_inner_grasps_and_the_known_part_program_read(monkeypatch):
    """The benchmarks' cells run the unknown-object program with outer grasps: a change to an
    inner-only vision field or a known_part_* controller field leaves their hashes (and the vision
    timing's) as they were, while the piston-rod figure's moves."""
    import services.estimation.config as config
    import services.vision.algorithm.params as params
    from experiments.report.figures import BY_NAME, config_hash

    names = ("realtime", "faults", "control", "sim-service", "vision", "piston-rods")

    def digests():
        return {n: config_hash(BY_NAME[n], BY_NAME[n].argv) for n in names}

    before = digests()
    original_vision, original_controller = params.VisionParams, config.ControllerConfig
    monkeypatch.setattr(params, "VisionParams", lambda **kw: dataclasses.replace(original_vision(**kw), inner_align_min_deg=45.0))
    monkeypatch.setattr(params, "service_params", lambda grasp=GraspType.OUTER, seed=0: dataclasses.replace(
        original_vision(grasp=grasp, seed=seed, max_valid_poses=params.SERVICE_VALID_POSES), inner_align_min_deg=45.0))
    load = original_controller.load
    monkeypatch.setattr(original_controller, "load", classmethod(
        lambda cls, path, overrides: dataclasses.replace(load(path, overrides), known_part_rearrangements_in_row=1)))
    after = digests()
    assert {n: after[n] for n in names[:-1]} == {n: before[n] for n in names[:-1]}
    assert after["piston-rods"] != before["piston-rods"]
