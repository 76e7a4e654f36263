"""Both experiments run end to end on tiny counts and write the clearing figures to summary.json
(a folder of the user's meshes for clutter-removal, the held-out meshes for unknown-objects)."""
import json

import pytest

from experiments import clutter_removal, unknown_objects

KEYS = ("success_rate", "success_rate_ci95", "declutter_rate", "declutter_rate_graspable", "spills", "rounds",
        "attempts", "parts_left_by_kind", "finish_reasons")


def _consistent(s: dict, r: dict) -> None:
    for k in KEYS:
        assert k in s, k
    assert r["parts_removed"] + r["spills"] + r["parts_left"] == r["parts_at_start"]
    if r["parts_at_start"]:
        assert s["declutter_rate"] == pytest.approx(r["parts_removed"] / r["parts_at_start"])
    assert sum(s["finish_reasons"].values()) == s["rounds"]


@pytest.mark.slow
def test_clutter_removal_on_a_folder_of_user_meshes(tmp_path, capsys):
    objects = tmp_path / "objects"
    objects.mkdir()
    for k, size in enumerate((0.03, 0.04, 0.05)):
        v = [(x, y, z) for x in (0, size) for y in (0, 0.6 * size) for z in (0, 0.5 * size)]
        (objects / f"block_{k}.obj").write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v))
    assert clutter_removal.main(["--rounds", "1", "--parts", "2", "--objects", str(objects), "--out", str(tmp_path / "out")]) == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    _consistent(s, s["result"])
    assert s["finished"] and s["rounds"] == 1 and s["mesh_set"] == "user"
    assert s["result"]["parts_fit_the_jaws"] == s["result"]["parts_at_start"]  # blocks 15-25 mm thick
    out = capsys.readouterr().out
    assert "round 1/1" in out and "declutter rate" in out and "config hash" in out


@pytest.mark.slow
def test_unknown_objects_on_heldout_meshes_records_the_set(tmp_path, capsys):
    assert unknown_objects.main(["--attempts", "1", "--parts", "3", "--holdout", "--modes", "pipelined",
                                 "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    _consistent(s, s["results"][0])
    assert s["blob_set"] == "holdout" and s["heldout_count"] == 100
    assert s["config"]["pile_spec"]["blob_set"] == "holdout"
    assert "declutter rate" in capsys.readouterr().out
