"""``binpick report``: run the README's experiments and benchmarks, write ``docs/report.json`` and the
plots (``docs/report/NAME.png``), and regenerate the README's figures table from the report.

Every figure records its command, the commit (and whether the tree was dirty), its config hash, the
machine (cores, load average at the start and the end), the date, its values (rates with their 95%
intervals) and the count they were measured over. ``--check`` compares the README's table with the
one docs/report.json generates, stale marks included, without running anything.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

from experiments.frozen import REPO, REPORT_OUTPUTS
from experiments.report.figures import BY_NAME, FIGURES, FigureSpec, Measured, config_hash
from experiments.report.table import README_PATH, REPORT_PATH, ReportError, check, load_report, render, rows, splice


def commit() -> tuple[str | None, bool | None]:
    """(HEAD's full hash, whether tracked files other than this command's outputs differ from it)."""
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10).stdout.strip()
        status = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no", "--", ".",
                                 *(f":!{p}" for p in REPORT_OUTPUTS)], capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None, None
    return (head or None), (bool(status) if head else None)


def plot(name: str, measured: Measured, path: Path) -> Path | None:
    """One horizontal bar panel per unit of the figure's values, rates in percent with their 95% intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_unit: dict[str, list[tuple[str, dict]]] = {}
    for key, v in measured.values.items():
        if v.get("value") is not None:
            by_unit.setdefault(v["unit"], []).append((key, v))
    if not by_unit:
        return None
    heights = [max(1.2, 0.3 * len(items) + 0.8) for items in by_unit.values()]
    fig, axes = plt.subplots(len(by_unit), 1, figsize=(9, sum(heights)), gridspec_kw={"height_ratios": heights}, squeeze=False)
    for ax, (unit, items) in zip(axes[:, 0], by_unit.items()):
        scale = 100.0 if unit == "rate" else 1.0
        labels = [k for k, _ in items]
        xs = [scale * v["value"] for _, v in items]
        err = None
        if all("ci95" in v for _, v in items):
            err = [[x - scale * v["ci95"][0] for x, (_, v) in zip(xs, items)],
                   [scale * v["ci95"][1] - x for x, (_, v) in zip(xs, items)]]
        ax.barh(labels, xs, xerr=err, capsize=3, color="tab:blue")
        positive = [x for x in xs if x > 0]
        if err is None and len(positive) == len(xs) and max(xs) > 100 * min(xs):
            ax.set_xscale("log")  # medians and tails of one figure lie decades apart
        ax.invert_yaxis()
        ax.set_xlabel("% (95% interval)" if unit == "rate" else unit)
        ax.tick_params(axis="y", labelsize=7)
    axes[0, 0].set_title(f"{name}: over {measured.count} {measured.count_of}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _own_plots(name: str, data: dict, plots_dir: Path) -> list[Path]:
    """The plots a command makes itself (listed under "plots" in its JSON, as piston-rods does), beside the report's."""
    out = []
    for src in map(Path, data.get("plots") or []):
        if src.suffix == ".png" and src.exists():
            dst = plots_dir / f"{name}-{src.name}"
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            out.append(dst)
    return out


def _machine(load_start: tuple[float, float, float]) -> dict:
    return {"cores": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "load_average_start": [round(x, 2) for x in load_start], "load_average_end": [round(x, 2) for x in os.getloadavg()]}


def run_command(argv: tuple[str, ...], spec: FigureSpec, work: Path) -> tuple[dict | None, dict]:
    """Run one figure's command with its output under ``work``; (its JSON or None, facts of the run)."""
    work.mkdir(parents=True, exist_ok=True)
    out = work / spec.name
    json_path = out / spec.json_name if spec.json_name else out.with_suffix(".json")
    log = out.with_suffix(".log")
    sha, dirty = commit()
    facts = {"commit": sha, "dirty": dirty, "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")}
    load_start = os.getloadavg()
    t0 = time.monotonic()
    cmd = [sys.executable, "-m", "binpick.cli.main", *argv[1:], "--out", str(out if spec.json_name else json_path)]
    with open(log, "w") as f:
        code = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=REPO).returncode
    facts.update(wall_s=round(time.monotonic() - t0, 1), machine=_machine(load_start), exit_code=code, log=str(log))
    if code not in spec.measured_exit_codes or not json_path.exists():
        return None, facts
    return json.loads(json_path.read_text()), facts


def measure(specs: list[FigureSpec], quick: bool, work: Path, report_path: Path, readme_path: Path, plots_dir: Path) -> int:
    """Run the figures' commands (each distinct command once), update the report and the README after each."""
    failed = 0
    done: dict[tuple[str, ...], tuple[dict | None, dict]] = {}
    for spec in specs:
        argv = spec.quick_argv if quick else spec.argv
        print(f"{spec.name}: {' '.join(argv)}", flush=True)
        if argv not in done:
            done[argv] = run_command(argv, spec, work)
        data, facts = done[argv]
        if data is None:
            print(f"  failed (exit {facts['exit_code']}); see {facts['log']}", file=sys.stderr, flush=True)
            failed += 1
            continue
        try:
            measured = spec.extract(data)
        except (KeyError, TypeError, IndexError, ValueError, ZeroDivisionError) as exc:
            print(f"  its JSON does not have what the figure reads ({type(exc).__name__}: {exc}); see {facts['log']}", file=sys.stderr)
            failed += 1
            continue
        png = plot(spec.name, measured, plots_dir / f"{spec.name}.png")
        pngs = ([png] if png else []) + _own_plots(spec.name, data, plots_dir)
        entry = {"name": spec.name, "what": spec.what, "figure": measured.text, "command": " ".join(argv), "argv": list(argv),
                 "quick": quick, "config_hash": config_hash(spec, argv), **facts,
                 "values": measured.values, "count": {"n": measured.count, "of": measured.count_of},
                 "plots": [str(p.relative_to(REPO)) if p.is_relative_to(REPO) else str(p) for p in pngs],
                 "source": "binpick report"}
        for k in ("exit_code", "log"):
            entry.pop(k)
        report = load_report(report_path)
        report["figures"] = [e for e in report.get("figures", []) if e["name"] != spec.name] + [entry]
        report["figures"].sort(key=lambda e: [f.name for f in FIGURES].index(e["name"]))
        report_path.parent.mkdir(parents=True, exist_ok=True)
        report_path.write_text(json.dumps(report, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        _write_readme(report, readme_path)
        print(f"  {measured.text}\n  config hash {entry['config_hash']}, over {measured.count} {measured.count_of}, "
              f"{facts['wall_s']} s", flush=True)
    return 1 if failed else 0


def _write_readme(report: dict, readme_path: Path) -> None:
    readme_path.write_text(splice(readme_path.read_text(encoding="utf-8"), render(report)), encoding="utf-8")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--list", action="store_true", help="list the figures with their commands and whether they are stale")
    parser.add_argument("--only", action="append", default=[], metavar="NAME", help="measure only this figure (repeatable)")
    parser.add_argument("--quick", action="store_true", help="small sizes (each figure's quick command); marked as such in the table")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 when the README's table is not the one docs/report.json generates (stale marks included)")
    parser.add_argument("--render", action="store_true", help="only regenerate the README's table from docs/report.json")
    parser.add_argument("--report", type=Path, default=REPORT_PATH, help="the report file (default: docs/report.json)")
    parser.add_argument("--readme", type=Path, default=README_PATH, help="the README whose table to write or check")
    parser.add_argument("--plots", type=Path, default=REPORT_PATH.parent / "report", help="folder of the plots (default: docs/report)")
    parser.add_argument("--work", type=Path, default=REPO / "out" / "report", help="the commands' outputs and logs (default: out/report)")
    args = parser.parse_args(argv)
    unknown = [n for n in args.only if n not in BY_NAME]
    if unknown:
        parser.error(f"unknown figure(s) {unknown}; see binpick report --list")
    try:
        report = load_report(args.report)
        if args.list:
            entries = {e["name"]: e for e in report.get("figures", [])}
            for spec, r in zip(FIGURES, rows(report)):
                state = "not measured" if spec.name not in entries else ("stale" if r.stale else "current")
                if entries.get(spec.name, {}).get("quick"):
                    state += " (quick)"
                print(f"{spec.name:<16} {state:<16} {'(long) ' if spec.long else ''}{' '.join(spec.argv)}\n"
                      f"{'':<16} {'':<16} quick: {' '.join(spec.quick_argv)}")
            return 0
        if args.check:
            problems = check(report, args.readme.read_text(encoding="utf-8"))
            for p in problems:
                print(f"binpick report --check: {p}", file=sys.stderr)
            if problems:
                print("regenerate the table with `binpick report --render` (or re-measure the stale figures)", file=sys.stderr)
            return 1 if problems else 0
        if args.render:
            _write_readme(report, args.readme)
            return 0
        specs = [BY_NAME[n] for n in args.only] if args.only else list(FIGURES)
        return measure(specs, args.quick, args.work, args.report, args.readme, args.plots)
    except ReportError as exc:
        print(f"binpick report: {exc}", file=sys.stderr)
        return 1
