"""The README's figures table, generated from ``docs/report.json``; stale marks from the config hashes.

A figure is stale when the config hash it was measured with is not the one the code gives for its
command now, or when it is unknown (figures from before ``binpick report`` that stated none).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from experiments.frozen import REPO
from experiments.report.figures import BY_NAME, FIGURES, config_hash

REPORT_PATH = REPO / "docs" / "report.json"
README_PATH = REPO / "README.md"
BEGIN, END = "<!-- figures:begin -->", "<!-- figures:end -->"
STALE = "**stale**"
HEADER = ("| what | figure | command | commit | config hash |", "|---|---|---|---|---|")


class ReportError(ValueError):
    """docs/report.json or the README's figures section is malformed."""


def load_report(path: Path = REPORT_PATH) -> dict:
    if not path.exists():
        return {"figures": []}
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ReportError(f"{path}: not JSON ({exc})") from exc
    unknown = [f.get("name") for f in report.get("figures", []) if f.get("name") not in BY_NAME]
    if unknown:
        raise ReportError(f"{path}: figures {unknown} are not in the registry (experiments/report/figures.py)")
    return report


@dataclass(frozen=True)
class Row:
    name: str
    stale: bool
    current_hash: str
    cells: tuple[str, str, str, str, str]

    def markdown(self) -> str:
        return "| " + " | ".join(self.cells) + " |"


def _commit_cell(entry: dict) -> str:
    if entry.get("commit"):
        return f"`{entry['commit'][:7]}{'-dirty' if entry.get('dirty') else ''}`"
    if entry.get("stated_commit"):
        return f"{entry['stated_commit']} (as stated)"
    if entry.get("readme_commit"):
        return f"not stated (in the README since `{entry['readme_commit'][:7]}`)"
    return "unknown"


def row(entry: dict, current_hash: str) -> Row:
    """One table row for a report entry, given the code's current config hash of its command."""
    recorded = entry.get("config_hash")
    stale = recorded != current_hash  # an unknown hash (None) is stale too
    figure = entry["figure"]
    machine = entry.get("machine")
    if machine:  # timings on a shared machine are only read with its load beside them
        figure += (f" (load average {machine['load_average_start'][0]:.1f} at the start, {machine['load_average_end'][0]:.1f} at the end, "
                   f"{machine['cores']} cores)")
    if entry.get("quick"):
        figure = f"*--quick sizes:* {figure}"
    if stale:
        figure = f"{STALE}: {figure}"
    if recorded is None:
        hash_cell = f"unknown (code: `{current_hash}`)"
    elif stale:
        hash_cell = f"`{recorded}` (code: `{current_hash}`)"
    else:
        hash_cell = f"`{recorded}`"
    command = entry["command"].replace("|", "\\|")
    return Row(entry["name"], stale, current_hash, (entry["what"], figure, f"`{command}`", _commit_cell(entry), hash_cell))


def rows(report: dict) -> list[Row]:
    """The rows in the registry's order; a registered figure with no entry yet gets a 'not measured' row."""
    by_name = {e["name"]: e for e in report.get("figures", [])}
    out = []
    for spec in FIGURES:
        entry = by_name.get(spec.name)
        if entry is None:
            entry = {"name": spec.name, "what": spec.what, "figure": "not measured yet", "command": " ".join(spec.argv),
                     "argv": list(spec.argv), "config_hash": None}
        out.append(row(entry, config_hash(spec, entry["argv"])))
    return out


def render(report: dict) -> str:
    """The text between the README's figure markers."""
    return "\n".join([*HEADER, *(r.markdown() for r in rows(report))])


def _section(readme: str) -> tuple[int, int]:
    b, e = readme.find(BEGIN), readme.find(END)
    if b < 0 or e < 0 or e < b:
        raise ReportError(f"the README has no '{BEGIN}' ... '{END}' section")
    return b + len(BEGIN), e


def readme_table(readme: str) -> str:
    b, e = _section(readme)
    return readme[b:e].strip("\n")


def splice(readme: str, table: str) -> str:
    b, e = _section(readme)
    return readme[:b] + "\n" + table + "\n" + readme[e:]


def check(report: dict, readme: str) -> list[str]:
    """What is wrong with the README's table against docs/report.json and the code's hashes ([] if nothing)."""
    problems = []
    expected = rows(report)
    got = readme_table(readme).splitlines()
    if tuple(got[:2]) != HEADER:
        problems.append("the table's header is not the generated one")
    got_rows = got[2:]
    names = [r.name for r in expected]
    for i, r in enumerate(expected):
        line = got_rows[i] if i < len(got_rows) else None
        if line == r.markdown():
            continue
        if line is None:
            problems.append(f"{r.name}: missing from the README's table")
            continue
        marked = f"| {STALE}:" in line
        if marked and not r.stale:
            problems.append(f"{r.name}: marked stale, but its config hash is the code's ({r.current_hash})")
        elif r.stale and not marked:
            problems.append(f"{r.name}: not marked stale, but its config hash is not the code's ({r.current_hash})")
        else:
            problems.append(f"{r.name}: the row differs from the one docs/report.json generates")
    if len(got_rows) > len(expected):
        problems.append(f"{len(got_rows) - len(expected)} rows in the README beyond the {len(names)} figures of docs/report.json")
    return problems
