"""An experiment's configuration hash covers everything that shapes its figures: settings files,
and the models the services build (the arm's stiffness and sag compensation, vision's parameters)."""
from __future__ import annotations

import dataclasses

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


def test_enums_are_frozen_by_value():
    config, _ = freeze(vision=VisionParams(grasp=GraspType.INNER))
    assert config["vision"]["grasp"] == GraspType.INNER.value
    assert frozen._jsonable(GraspType.OUTER) == GraspType.OUTER.value
