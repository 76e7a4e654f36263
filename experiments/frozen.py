"""An experiment's frozen configuration: everything that shapes its figures, and its hash."""
from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import subprocess
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _jsonable(value):
    if dataclasses.is_dataclass(value):
        return _jsonable(dataclasses.asdict(value))
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, enum.Enum):
        return value.value
    return value


def outer_grasp_vision(params) -> dict:
    """Vision parameters without ``INNER_ONLY_FIELDS``: what an estimate of outer grasps reads."""
    from services.vision.algorithm.params import INNER_ONLY_FIELDS

    return {k: v for k, v in dataclasses.asdict(params).items() if k not in INNER_ONLY_FIELDS}


def service_models(inner_grasps: bool = True) -> dict:
    """What the services build beside their settings files and shapes the figures too: the
    controller's arm model (kinematics, stiffness, whether it compensates the sag, its soft limits)
    and the vision parameters (Algorithm 1's margins, searches and thresholds), as the experiments
    build them.

    inner_grasps=False: the experiment's program asks vision for outer grasps only, so the
    parameters only inner grasps read (``INNER_ONLY_FIELDS``) are left out: a change to them
    leaves its figures current (tests/experiments/test_frozen.py checks that outer grasps never
    read them)."""
    from binpick.cell.cell import load_cell
    from services.estimation.arm import ArmModel
    from services.vision.algorithm.params import service_params

    arm = ArmModel(load_cell())
    vision = service_params()
    if not inner_grasps:
        vision = outer_grasp_vision(vision)
    return {"arm": {"params": arm.params, "compensate_deflection": arm.compensate_deflection,
                    "soft_limit_margin_rad": arm.soft_limit_margin_rad}, "vision": vision}


def unknown_object_controller(config) -> dict:
    """A controller configuration as the unknown-object experiments freeze it: without the fields
    named ``known_part_*``, which only the known-part program reads (a change to them leaves the
    unknown-object figures current)."""
    return {k: v for k, v in dataclasses.asdict(config).items() if not k.startswith("known_part_")}


# what ``binpick report`` writes: a change to them alone is no change of the code that measures
REPORT_OUTPUTS = ("docs/report.json", "docs/report", "README.md")


def code_version() -> str:
    """HEAD's short hash, "-dirty" when tracked files other than the report's outputs differ from it."""
    try:
        rev = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no", "--", ".",
                                *(f":!{p}" for p in REPORT_OUTPUTS)], capture_output=True, text=True, timeout=5).stdout.strip()
        return rev + ("-dirty" if dirty else "") if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def freeze(**parts) -> tuple[dict, str]:
    """The configuration as JSON-ready data and its 16-hex-digit hash (code version excluded from the hash)."""
    config = _jsonable(parts)
    digest = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]
    return config, digest
