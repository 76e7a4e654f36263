"""A second terminal finds the running cell: the launcher announces its endpoint under runs/latest,
the client tools connect there when given no endpoint, and a dead launcher's file is ignored."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest

from binpick.launch import Launcher, parse_deployment
from binpick.launch.running_cell import RUNNING_CELL_FILE, announce, find_running_cell, withdraw
from binpick.service.frame import add_common_args, settings_from_args
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT
from conftest import run_binpick
from support.launching import deployment, probe


def tool_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_common_args(parser)
    return parser.parse_args(list(argv))


@pytest.fixture
def runs_root(tmp_path, monkeypatch):
    root = tmp_path / "runs"
    root.mkdir()
    monkeypatch.setenv("BINPICK_RUNS_DIR", str(root))
    return root


def test_an_announced_cell_is_found_until_it_is_withdrawn(runs_root):
    run = runs_root / "20261220-120000"
    run.mkdir()
    announce(run, "tcp/127.0.0.1:17447", "cellx")
    found = find_running_cell()
    assert found is not None and found.endpoint == "tcp/127.0.0.1:17447" and found.cell == "cellx"
    assert (runs_root / "latest").resolve() == run.resolve()
    withdraw(run)
    assert find_running_cell() is None


def test_a_file_left_by_a_dead_launcher_is_ignored(runs_root):
    run = runs_root / "old"
    run.mkdir()
    announce(run, "tcp/127.0.0.1:17447", "cell0")
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True).stdout
    body = json.loads((run / RUNNING_CELL_FILE).read_text())
    body["pid"] = int(dead)
    (run / RUNNING_CELL_FILE).write_text(json.dumps(body))
    assert find_running_cell() is None


def test_tools_connect_to_the_announced_cell_unless_told_otherwise(runs_root):
    run = runs_root / "r"
    run.mkdir()
    announce(run, "tcp/127.0.0.1:17448", "cell0")
    assert settings_from_args(tool_args(), discover=True).connect == ("tcp/127.0.0.1:17448",)
    assert settings_from_args(tool_args("--connect", "tcp/127.0.0.1:1"), discover=True).connect == ("tcp/127.0.0.1:1",)
    # services are always told where to connect; they never look
    assert settings_from_args(tool_args()).connect == (DEFAULT_ROUTER_ENDPOINT,)
    withdraw(run)
    assert settings_from_args(tool_args(), discover=True).connect == (DEFAULT_ROUTER_ENDPOINT,)


def test_binpick_status_reaches_a_launched_cell_with_no_endpoint_given(runs_root, launched):
    launcher = Launcher(parse_deployment(deployment([probe("p1")], cell="findme")), run_dir=runs_root / "live",
                        out=lambda line: None)
    launched.append(launcher)
    launcher.start()
    # no --connect, no --cell: both come from runs/latest
    status = run_binpick("status", "--brief", timeout=30)
    assert status.stdout.split() == ["p1"]
    launcher.stop()
    assert find_running_cell() is None
    after = run_binpick("status", "--brief", "--cell", "findme", "--timeout", "0.5", check=False, timeout=30)
    assert after.returncode != 0 and "p1" not in after.stdout
