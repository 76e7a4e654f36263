"""The demo's exit status says how the run ended, and its router takes the default port when free."""
from __future__ import annotations

import socket

from experiments.demo import DEFAULT_ROUTER_PORT, exit_status, port_is_free, router_port
from services.estimation.controller import DRIVE_FAULT_DETAIL


def test_a_run_the_controller_ended_exits_zero_even_after_recovered_faults():
    assert exit_status("the bin is empty", "placed", drive_faults=2) == (0, None)
    assert exit_status("no graspable part: 4 replies without a pose in a row", "placed", 0)[0] == 0


def test_a_run_that_ended_on_a_drive_fault_exits_non_zero_with_one_line():
    status, why = exit_status("4 failed attempts in a row", DRIVE_FAULT_DETAIL, drive_faults=4)
    assert status == 1 and "drive fault" in why and "\n" not in why


def test_time_limit_and_interruption():
    assert exit_status("time limit", "placed", 0)[0] == 1
    assert exit_status("interrupted", "", 0)[0] == 130


def test_router_port_is_the_default_when_free_else_another():
    assert router_port(12345) == 12345
    if port_is_free(DEFAULT_ROUTER_PORT):
        assert router_port(0) == DEFAULT_ROUTER_PORT
        with socket.socket() as taken:
            taken.bind(("127.0.0.1", DEFAULT_ROUTER_PORT))
            other = router_port(0)
            assert other != DEFAULT_ROUTER_PORT and port_is_free(other)
    else:
        assert router_port(0) != DEFAULT_ROUTER_PORT
