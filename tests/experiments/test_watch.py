"""`binpick watch` on a cell where nothing happens: it ends at its time limit with a summary of nothing,
and says where it looked."""
from __future__ import annotations

import json

from conftest import run_binpick


def test_watch_ends_at_its_time_limit_and_writes_an_empty_summary(zenoh_router, tmp_path):
    out = tmp_path / "summary.json"
    result = run_binpick("watch", "--connect", zenoh_router, "--max-wall-s", "1.5", "--out", str(out), timeout=60)
    assert f"cell cell0 at {zenoh_router}; alive: nobody yet" in result.stdout
    summary = json.loads(out.read_text())
    assert summary["attempts"] == 0 and summary["finished"] == "time limit"
    assert summary["attempt_outcomes"] == [] and summary["attempt_end_wall_s"] == []


def test_watch_without_a_router_is_a_one_line_error(tmp_path):
    from conftest import free_port

    result = run_binpick("watch", "--connect", f"tcp/127.0.0.1:{free_port()}", "--max-wall-s", "1", check=False, timeout=60)
    assert result.returncode == 1
    assert "no router answers at" in result.stderr and "Traceback" not in result.stderr
