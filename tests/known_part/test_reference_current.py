"""The shipped stop-rule reference (config/parts/piston_rod_reference.json: the rod's features, their
covariance and the SKLD threshold, from dedicated estimation runs) was made on the emulator the code
has now. Its threshold is a quantile of those runs' divergences, so an emulator whose noise,
stiffness or calibration errors changed since needs a new one (`binpick experiment piston-rods
--make-reference 24 --seed 500`); it had once been made before the stiffness fix and kept."""
from __future__ import annotations

import json

from experiments.piston_rods import EMULATOR_CONFIG, PART
from services.estimation.known_part.reference import reference_path


def test_the_reference_was_made_on_the_emulator_of_the_code():
    meta = json.loads(reference_path(PART).read_text())
    assert meta["emulator_config_hash"] == EMULATOR_CONFIG.config_hash(), (
        "the emulator changed since config/parts/piston_rod_reference.json was made: "
        "run `binpick experiment piston-rods --make-reference 24 --seed 500` and re-measure the piston-rods figure")
    assert meta["runs"] >= 20 and meta["threshold"] > 0
