"""How a second terminal finds the cell that a launcher (``binpick demo``, ``binpick launch``) runs.

The launcher writes ``<run dir>/cell.json`` (its router endpoint, the cell name, its pid) once its
router is up and points ``<runs root>/latest`` at the run folder; the client tools (``status``,
``get``, ``record``, ``replay``) look there first when no endpoint is given, so nobody copies a
port from one terminal to another. The file goes when the launcher stops; a file whose launcher
died is ignored (its pid is gone).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

RUNNING_CELL_FILE = "cell.json"
LATEST_LINK = "latest"
# where the tools look: the runs folder of the current directory, or this variable's
RUNS_ROOT_ENV = "BINPICK_RUNS_DIR"


@dataclass(frozen=True)
class RunningCell:
    endpoint: str
    cell: str
    pid: int
    run_dir: Path
    zenoh_config: Path | None = None  # a client config (TLS, credentials) the tools should use


def runs_root() -> Path:
    return Path(os.environ.get(RUNS_ROOT_ENV) or "runs")


def announce(run_dir: Path, endpoint: str, cell: str, zenoh_config: Path | None = None) -> None:
    """Write the run folder's ``cell.json`` and point ``latest`` beside it at the folder."""
    run_dir = Path(run_dir)
    body = {"endpoint": endpoint, "cell": cell, "pid": os.getpid(),
            "zenoh_config": str(zenoh_config) if zenoh_config else None}
    tmp = run_dir / (RUNNING_CELL_FILE + ".tmp")
    tmp.write_text(json.dumps(body, indent=2) + "\n")
    tmp.replace(run_dir / RUNNING_CELL_FILE)
    link = run_dir.parent / LATEST_LINK
    try:
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(run_dir.resolve(), target_is_directory=True)
    except OSError:
        pass  # a file system without symlinks: the tools then need --connect


def withdraw(run_dir: Path) -> None:
    """Remove the run folder's ``cell.json`` (the launcher stopped); ``latest`` keeps pointing at
    the run folder, whose logs and recording stay of interest."""
    try:
        (Path(run_dir) / RUNNING_CELL_FILE).unlink()
    except FileNotFoundError:
        pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def find_running_cell(root: Path | None = None) -> RunningCell | None:
    """The cell the newest launcher under ``root`` (default :func:`runs_root`) runs, if it still runs."""
    path = (root if root is not None else runs_root()) / LATEST_LINK / RUNNING_CELL_FILE
    try:
        body = json.loads(path.read_text())
        cell = RunningCell(str(body["endpoint"]), str(body["cell"]), int(body["pid"]), path.parent.resolve(),
                           Path(body["zenoh_config"]) if body.get("zenoh_config") else None)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return cell if _alive(cell.pid) else None
