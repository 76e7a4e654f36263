"""The reference features f_Q, Sigma_fQ of a known part for the stop rule (Eq. 7), from a file.

f_Q is the CAD value [m, I1, I2, I3]; Sigma_fQ and the J_KL threshold come from dedicated estimation
runs in the emulator: Sigma_fQ is the mean of the feature covariance the estimator reaches at a
reference time into the transfer (the precision the stop rule should wait for; see
:mod:`services.estimation.inertial.stop_rule`), the threshold a quantile of those runs' J_KL at
that time (their estimates are biased by the calibration errors, so J_KL at Sigma_O = Sigma_Q sits
above the 2 chi2_4 of an unbiased estimate). The file is
``config/parts/<part>_reference.json``, written by the command it names in its "command" field.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from binpick.cell.parts import CONFIG_DIR
from services.estimation.inertial import ReferenceFeatures


def reference_path(part_name: str) -> Path:
    return CONFIG_DIR / f"{part_name}_reference.json"


def load_reference(part_name: str, path: str | Path | None = None) -> ReferenceFeatures:
    """f_Q (4,) and Sigma_fQ (4, 4) of ``part_name`` from its reference file."""
    with open(path or reference_path(part_name), encoding="utf-8") as f:
        d = json.load(f)
    return ReferenceFeatures.from_covariance(np.array(d["f"]), np.array(d["cov"]))


def load_threshold(part_name: str, path: str | Path | None = None) -> float | None:
    """The J_KL threshold the reference file was calibrated with (None: the file has none)."""
    with open(path or reference_path(part_name), encoding="utf-8") as f:
        d = json.load(f)
    return float(d["threshold"]) if "threshold" in d else None


def save_reference(part_name: str, f_cad: np.ndarray, cov: np.ndarray, meta: dict, path: str | Path | None = None) -> Path:
    """Write the reference file: CAD features, their covariance and how they were made (``meta``)."""
    out = Path(path or reference_path(part_name))
    d = {"part": part_name, "f": [float(x) for x in f_cad], "cov": np.asarray(cov, float).tolist(), **meta}
    with open(out, "w", encoding="utf-8") as fh:
        json.dump(d, fh, indent=2)
        fh.write("\n")
    return out
