"""``binpick bench faults``: how a case is judged from the launcher's events, the stats keys and the
cycle events (in process), and two cheap cases end to end against a real-time cell (long)."""
from __future__ import annotations

import json
import signal
import types

import pytest

from bench import faults
from binpick.launch.launcher import LaunchEvent


def _cell(events, placed=(), drive_fault_events=()):
    cycles = faults.CycleLog(placed=list(placed), drive_fault_events=list(drive_fault_events))
    return types.SimpleNamespace(launcher=types.SimpleNamespace(t0_s=100.0, events=events), cycles=cycles)


def _stats(**by_service):
    return {s: dict(by_service.get(s, {})) for s in faults.SERVICES}


def _judge(fault, events, placed=(), before=None, after=None, drive_fault_events=()):
    case = faults.Case("x", "", lambda cell, args: fault)
    return faults.judge(case, fault, _cell(events, placed, drive_fault_events), before or _stats(), after or _stats(),
                        t_end=fault.t1 + 20.0, max_recovery_s=10.0, load1=0.5)


def test_the_campaigns_own_kill_is_no_crash_but_a_second_exit_is():
    fault = faults.Fault(t0=110.0, t1=110.0, target="sim", killed_pid=7)
    killed = LaunchEvent(10.5, "sim", "crashed", "crashed (killed by SIGKILL)", {"code": -signal.SIGKILL})
    row = _judge(fault, [killed], placed=[115.0])
    assert (row["crashes"], row["recovery_s"], row["passed"]) == (0, 5.0, True)
    again = LaunchEvent(14.0, "sim", "crashed", "crashed (exit code 1)\n    | Traceback", {"code": 1})
    row = _judge(fault, [killed, again], placed=[115.0])
    assert row["crashes"] == 1 and row["crash_lines"] == ["sim: crashed (exit code 1)"] and not row["passed"]


def test_a_stall_of_the_stopped_service_is_expected_one_after_it_or_of_another_is_not():
    fault = faults.Fault(t0=110.0, t1=112.0, target="controller", stopped=True)
    during = LaunchEvent(10.2, "controller", "stalled", "alive but no progress for 100 ms", {})
    after = LaunchEvent(13.0, "controller", "stalled", "alive but no progress for 100 ms", {})
    other = LaunchEvent(11.0, "vision", "stalled", "alive but no progress for 500 ms", {})
    row = _judge(fault, [during], placed=[116.0])
    assert (row["stalls"], row["stalls_expected"], row["passed"]) == (0, 1, True)
    row = _judge(fault, [during, after, other], placed=[116.0])
    assert (row["stalls"], row["stalls_expected"], row["passed"]) == (2, 1, False)
    # stopped for the launcher's 2 s: its restart of the stopped service is what it must do
    restart = LaunchEvent(12.1, "controller", "stall_restart", "no progress for 2.1 s: stopping pid 3", {})
    crashed = LaunchEvent(12.3, "controller", "crashed", "crashed (exit code 0)", {"code": 0})
    row = _judge(fault, [during, restart, crashed], placed=[119.0])
    assert (row["crashes"], row["stalls"], row["stalls_expected"], row["passed"]) == (0, 0, 2, True)


def test_a_restart_for_a_stall_is_a_stall_not_a_crash():
    fault = faults.Fault(t0=110.0, t1=110.0)
    events = [LaunchEvent(9.0, "vision", "stall_restart", "no progress for 2 s: stopping pid 3", {}),
              LaunchEvent(11.0, "vision", "crashed", "crashed (exit code 0)", {"code": 0})]
    row = _judge(fault, events, placed=[112.0])
    assert (row["crashes"], row["stalls"]) == (0, 0)  # the stall began before the case: not its
    events[0] = LaunchEvent(10.5, "vision", "stall_restart", "no progress for 2 s: stopping pid 3", {})
    row = _judge(fault, events, placed=[112.0])
    assert (row["crashes"], row["stalls"]) == (0, 1)


def test_losses_faults_and_a_slow_recovery_fail_a_case():
    fault = faults.Fault(t0=110.0, t1=110.0, sent=1)
    before = _stats(recorder={"dropped_backlog": 3.0}, sim={"drive_faults": 1.0, "dropped_malformed": 2.0})
    after = _stats(recorder={"dropped_backlog": 5.0, "malformed": 1.0}, sim={"drive_faults": 1.0, "dropped_malformed": 3.0})
    row = _judge(fault, [], placed=[105.0, 112.0], before=before, after=after)
    assert (row["messages_lost"], row["drive_faults"], row["recovery_s"]) == (2, 0, 2.0)
    assert row["refused"] == {"sim": 1, "vision": 0, "controller": 0, "recorder": 1} and not row["passed"]
    row = _judge(fault, [], placed=[125.0], drive_fault_events=[111.0])
    assert (row["drive_faults"], row["recovery_s"], row["passed"]) == (1, 15.0, False)
    assert _judge(fault, [], placed=[])["recovery_s"] is None


def test_a_placed_report_sent_before_the_fault_does_not_count_one_from_a_new_emulator_does():
    log = faults.CycleLog(placed=[111.0], placed_stamps_ns=[5_000_000_000])
    assert log.first_placed_after(110.0, stamp_ns=6_000_000_000) is None  # arrived late: sent before the fault
    assert log.first_placed_after(110.0, stamp_ns=4_000_000_000) == 111.0
    assert log.first_placed_after(110.0, stamp_ns=60_000_000_000) == 111.0  # a restarted emulator's clock
    assert log.first_placed_after(112.0) is None


def test_cases_are_chosen_by_name_or_pattern_in_the_tables_order():
    assert [c.name for c in faults.select_cases("kill_sim,command_*")] == ["kill_sim", "command_3_positions", "command_stamp_2_64"]
    assert len(faults.select_cases(None)) == len(faults.CASES)
    with pytest.raises(SystemExit):
        faults.select_cases("no_such_case")
    assert all(c.name in faults.parser().format_help() for c in faults.CASES)


def _row(recovery_s, stalls=0, run_ended_by_pile=None, cell="cell0", starved=0):
    return {"crashes": 0, "stalls": stalls, "messages_lost": 0, "drive_faults": 0, "recovery_s": recovery_s,
            "crash_lines": [], "stall_lines": ["recorder stalled"] * stalls, "notes": [], "cell": cell,
            "starved": starved, "starved_lines": ["vision starved"] * starved,
            "run_ended_by_pile": run_ended_by_pile, "passed": recovery_s is not None and stalls == 0}


def test_a_case_the_pile_cut_short_runs_again_and_what_its_first_try_saw_still_counts(tmp_path):
    campaign = faults.Campaign(faults.parser().parse_args([]), tmp_path)
    campaign.say = lambda line: None
    tries = iter([_row(None, stalls=1, run_ended_by_pile="no graspable part", starved=2), _row(4.0, cell="cell1", starved=1)])
    campaign._run_case_once = lambda case: next(tries)
    row = campaign.run_case(faults.CASES[0])
    assert row["recovery_s"] == 4.0 and row["cell"] == "cell1"
    assert row["stalls"] == 1 and not row["passed"]  # the first try's stall is not forgotten
    assert row["starved"] == 3 and len(row["starved_lines"]) == 3  # nor what it saw starved
    assert "the pile ended the run" in row["notes"][0]
    # a case with no placed part for another reason (failures in a row) is not run again
    campaign._run_case_once = lambda case: _row(None, run_ended_by_pile=None)
    assert campaign.run_case(faults.CASES[0])["recovery_s"] is None


@pytest.mark.long
def test_two_malformed_inputs_against_a_running_cell_are_refused_and_the_cell_carries_on(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "faults.json"
    faults.main(["--cases", "command_3_positions,depth_step_1281", "--run-root", str(tmp_path / "runs"),
                 "--out", str(out), "--recovery-timeout-s", "120"])
    result = json.loads(out.read_text())
    rows = {r["case"]: r for r in result["cases"]}
    assert set(rows) == {"command_3_positions", "depth_step_1281"}
    assert all("error" not in r for r in rows.values()), rows
    # what the judge says of a bad input whatever the machine's load: no service crashed, the
    # recorder lost nothing, each bad message was counted and dropped by the service it was meant
    # for. (Stalls, drive faults and how soon a part is placed after it depend on the load: on a
    # 2-core machine at a load average of 20 the stall watch restarts a starved vision; the
    # campaign's table says so, this test does not judge it.)
    assert all(r["crashes"] == 0 and r["messages_lost"] == 0 for r in rows.values()), rows
    assert rows["command_3_positions"]["refused"]["sim"] >= 1
    assert rows["depth_step_1281"]["refused"]["vision"] >= 1
    assert result["recordings"] and all(r["ok"] and r["finalised"] for r in result["recordings"]), result["recordings"]
