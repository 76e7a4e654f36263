"""``binpick report``: the README's figures table is the one docs/report.json generates, a figure is
marked stale exactly when its config hash is not the code's, and the hash moves with what determines
the figure (a fast check: hashes, not reruns)."""
from __future__ import annotations

import copy
import json
import re

import pytest

import experiments.report.figures as figures
from experiments.report import cli
from experiments.report.figures import BY_NAME, FIGURES, config_hash
from experiments.report.table import BEGIN, END, README_PATH, REPORT_PATH, STALE, check, load_report, readme_table, render, splice
from services.vision.algorithm.params import VisionParams


def test_the_readme_table_is_the_one_docs_report_json_generates():
    problems = check(load_report(REPORT_PATH), README_PATH.read_text(encoding="utf-8"))
    assert problems == [], "\n".join(problems) + "\n(run `binpick report --render`)"


def test_the_readme_marks_stale_exactly_the_figures_whose_hash_is_not_the_codes():
    report = load_report(REPORT_PATH)
    lines = readme_table(README_PATH.read_text(encoding="utf-8")).splitlines()[2:]
    entries = {e["name"]: e for e in report["figures"]}
    assert len(lines) == len(FIGURES)
    for spec, line in zip(FIGURES, lines):
        entry = entries.get(spec.name)
        recorded = entry["config_hash"] if entry else None
        stale = recorded is None or recorded != config_hash(spec, entry["argv"] if entry else spec.argv)
        assert (f"| {STALE}:" in line) == stale, (spec.name, recorded, line[:200])


def _current_report() -> dict:
    """Every registered figure, measured (as far as its hash goes) with the code's configuration."""
    return {"figures": [{"name": s.name, "what": s.what, "figure": f"figure of {s.name}", "command": " ".join(s.argv),
                         "argv": list(s.argv), "quick": False, "config_hash": config_hash(s, s.argv), "commit": "0" * 40}
                        for s in FIGURES]}


def test_check_finds_a_missing_or_a_wrong_stale_mark():
    report = _current_report()
    readme = f"# x\n\n{BEGIN}\n{render(report)}\n{END}\n"
    assert check(report, readme) == []
    assert STALE not in readme

    old = copy.deepcopy(report)
    old["figures"][0]["config_hash"] = "0123456789abcdef"  # measured with another configuration
    assert f"| {STALE}:" in render(old).splitlines()[2]
    problems = check(old, readme)  # the README still shows it current
    assert len(problems) == 1 and "not marked stale" in problems[0] and FIGURES[0].name in problems[0]

    unknown = copy.deepcopy(report)
    unknown["figures"][1]["config_hash"] = None  # an unknown hash is stale too
    assert "not marked stale" in check(unknown, readme)[0]

    marked = readme.replace(f"| figure of {FIGURES[2].name}", f"| {STALE}: figure of {FIGURES[2].name}")
    problems = check(report, marked)
    assert len(problems) == 1 and "marked stale, but" in problems[0]

    edited = readme.replace(f"figure of {FIGURES[3].name}", "a figure typed in")
    assert check(report, edited) == [f"{FIGURES[3].name}: the row differs from the one docs/report.json generates"]


def test_a_figure_hash_moves_with_its_arguments_and_configuration_not_with_its_output(monkeypatch):
    vision, kinematics = BY_NAME["vision"], BY_NAME["kinematics"]
    base = config_hash(vision, vision.argv)
    assert re.fullmatch(r"[0-9a-f]{16}", base)
    assert config_hash(vision, [*vision.argv, "--out", "elsewhere.json"]) == base
    assert config_hash(vision, [*vision.argv, "--out=x.json"]) == base
    assert config_hash(vision, vision.quick_argv) != base
    k = config_hash(kinematics, kinematics.argv)
    monkeypatch.setattr(figures, "_vision_params", lambda: VisionParams(max_valid_poses=VisionParams().max_valid_poses + 1))
    assert config_hash(vision, vision.argv) != base
    assert config_hash(kinematics, kinematics.argv) == k
    monkeypatch.setattr(figures, "_file_sha256", lambda path: "edited" if path == "bench/kinematics.py" else None)
    assert config_hash(kinematics, kinematics.argv) != k  # what the benchmark times is part of it


def test_an_experiment_figure_hash_covers_its_sizes_and_settings():
    uo, pr = BY_NAME["unknown-objects"], BY_NAME["piston-rods"]
    assert config_hash(uo, uo.quick_argv) != config_hash(uo, uo.argv)  # the attempt count
    assert config_hash(uo, [*uo.argv, "--set", "sequential=true"]) != config_hash(uo, uo.argv)  # a controller setting
    assert config_hash(pr, pr.quick_argv) != config_hash(pr, pr.argv)  # the pick and rod counts
    assert config_hash(pr, [*pr.argv, "--jobs", "1"]) == config_hash(pr, pr.argv)  # results do not depend on it
    assert config_hash(pr, [*pr.argv[:-1], "2000"]) != config_hash(pr, pr.argv)  # the first seed
    assert config_hash(pr, [*pr.argv, "--out", "/tmp/x"]) == config_hash(pr, pr.argv)


def test_report_measures_a_figure_and_writes_its_row(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(README_PATH.read_text(encoding="utf-8"), encoding="utf-8")
    report_path = tmp_path / "report.json"
    report_path.write_text(REPORT_PATH.read_text(encoding="utf-8"), encoding="utf-8")
    args = ["--report", str(report_path), "--readme", str(readme), "--plots", str(tmp_path / "plots"), "--work", str(tmp_path / "work")]
    spec = BY_NAME["kinematics"]
    assert cli.main([*args, "--quick", "--only", "kinematics"]) == 0

    entry = next(e for e in json.loads(report_path.read_text())["figures"] if e["name"] == "kinematics")
    assert entry["quick"] and entry["argv"] == list(spec.quick_argv)
    assert entry["config_hash"] == config_hash(spec, spec.quick_argv)
    assert entry["count"]["n"] == 1000 and entry["machine"]["cores"] >= 1 and len(entry["machine"]["load_average_end"]) == 3
    assert re.fullmatch(r"[0-9a-f]{40}", entry["commit"]) and isinstance(entry["dirty"], bool) and entry["date"]
    ik = entry["values"]["inverse_kinematics median"]
    assert ik["unit"] == "us" and ik["n"] == 1000 and 0 < ik["value"] < 1e5
    assert (tmp_path / "plots" / "kinematics.png").stat().st_size > 0
    row = next(line for line in readme_table(readme.read_text()).splitlines() if f"`{' '.join(spec.quick_argv)}`" in line)
    assert "*--quick sizes:*" in row and STALE not in row
    assert cli.main([*args, "--check"]) == 0

    data = json.loads(report_path.read_text())
    next(e for e in data["figures"] if e["name"] == "kinematics")["config_hash"] = "0" * 16
    report_path.write_text(json.dumps(data))
    assert cli.main([*args, "--check"]) == 1  # the README shows it current, the hash says stale
    assert cli.main([*args, "--render"]) == 0 and cli.main([*args, "--check"]) == 0


def test_a_readme_without_the_markers_is_a_clear_error():
    from experiments.report.table import ReportError

    with pytest.raises(ReportError, match="figures:begin"):
        splice("# no table here\n", "| a |")
