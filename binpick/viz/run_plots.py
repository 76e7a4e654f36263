"""Pictures beside a run's ``summary.json``: a per-attempt timeline of the cycle's phases (paper
Fig. 6), success and parts left by kind, and the dead time per cycle. Made from the evaluator's
event log and the summary, with matplotlib's Agg backend (no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# The phases of Fig. 6 as the programs name them (services/estimation/programs), in cycle order.
PHASES = ("wait_vision", "approach", "grasp", "depart", "transfer", "release", "shed")
_PALETTE = plt.get_cmap("tab20").colors
_NOT_PHASES = {"run", "attempt"}  # the whole run and the attempt itself are not phases of it


def phase_spans(phase_log: list[tuple[int, str, str]]) -> list[dict]:
    """Per attempt: its start (s) and the (phase, start, end) spans in seconds since it started.
    The wait for vision before an attempt counts towards that attempt (it is the dead time)."""
    attempts: list[dict] = []
    open_at: dict[str, int] = {}
    pending: list[tuple[str, int, int]] = []  # spans that ended before the next attempt started
    for stamp, phase, edge in phase_log:
        if phase == "attempt" and edge == "start":
            attempts.append({"start_ns": stamp, "spans": pending})
            pending = []
        elif phase in _NOT_PHASES:
            continue
        elif edge == "start":
            open_at[phase] = stamp
        elif edge == "end" and phase in open_at:
            span = (phase, open_at.pop(phase), stamp)
            (attempts[-1]["spans"] if attempts and phase != "wait_vision" else pending).append(span)
    return [{"start_s": a["start_ns"] * 1e-9,
             "spans": [(p, (t0 - a["start_ns"]) * 1e-9, (t1 - a["start_ns"]) * 1e-9) for p, t0, t1 in a["spans"]]}
            for a in attempts]


def timeline_png(path: Path, runs: list[list[dict]], title: str) -> None:
    rows = [a for run in runs for a in run]
    seen = list(PHASES) + sorted({s[0] for a in rows for s in a["spans"]} - set(PHASES))  # the known-part program has phases of its own
    colours = {p: _PALETTE[i % len(_PALETTE)] for i, p in enumerate(seen)}
    fig, ax = plt.subplots(figsize=(10, 1.6 + 0.22 * max(len(rows), 1)))
    for i, a in enumerate(rows):
        for phase, t0, t1 in a["spans"]:
            ax.barh(i, max(t1 - t0, 0.01), left=t0, color=colours[phase], height=0.8)
    ax.set_yticks(range(len(rows)), [str(i + 1) for i in range(len(rows))], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("time since the attempt started, s (the wait for vision before it is negative)")
    ax.set_ylabel("attempt")
    ax.set_title(title)
    used = [p for p in seen if any(s[0] == p for a in rows for s in a["spans"])]
    ax.legend([plt.Rectangle((0, 0), 1, 1, color=colours[p]) for p in used], used, fontsize=7,
              loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def outcomes_png(path: Path, by_kind: dict, left_by_kind: dict, title: str) -> None:
    kinds = sorted(set(by_kind) | set(left_by_kind))
    x = np.arange(len(kinds))
    fig, ax = plt.subplots(figsize=(max(5, 1.1 * len(kinds) + 2), 3.6))
    att = [by_kind.get(k, {}).get("attempts", 0) for k in kinds]
    ok = [by_kind.get(k, {}).get("successes", 0) for k in kinds]
    left = [left_by_kind.get(k, 0) for k in kinds]
    ax.bar(x - 0.27, att, 0.27, label="attempts", color="0.7")
    ax.bar(x, ok, 0.27, label="placed", color="tab:green")
    ax.bar(x + 0.27, left, 0.27, label="left in the bin", color="tab:red")
    ax.set_xticks(x, kinds, rotation=20, fontsize=8)
    ax.set_ylabel("parts")
    ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def dead_time_png(path: Path, dead_times_s: list[float], title: str) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.2))
    d_ms = 1e3 * np.asarray(dead_times_s, float)
    ax.bar(np.arange(1, len(d_ms) + 1), d_ms, color="tab:purple")
    ax.set_xlabel("cycle (release to the next approach)")
    ax.set_ylabel("dead time, ms")
    med = float(np.median(d_ms)) if d_ms.size else float("nan")
    ax.set_title(f"{title}: median {med:.0f} ms, mean {float(np.mean(d_ms)) if d_ms.size else float('nan'):.0f} ms")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_plots(out_dir: Path, phase_logs: list[list[tuple[int, str, str]]], summary: dict, name: str = "", title: str = "") -> list[str]:
    """The three PNGs for one run (or one mode of an experiment, ``name`` prefixing the files); returns their paths."""
    out_dir = Path(out_dir)
    prefix = f"{name}_" if name else ""
    title = title or name or "run"
    files = [out_dir / f"{prefix}timeline.png", out_dir / f"{prefix}outcomes.png", out_dir / f"{prefix}dead_time.png"]
    timeline_png(files[0], [phase_spans(log) for log in phase_logs], f"{title}: the phases of each attempt (Fig. 6)")
    outcomes_png(files[1], summary.get("by_kind", {}), summary.get("parts_in_bin_at_end_by_kind", summary.get("parts_left_by_kind", {})),
                 f"{title}: success and parts left by kind")
    dead_time_png(files[2], summary.get("dead_times_s", []), f"{title}: dead time per cycle")
    return [str(f) for f in files]
