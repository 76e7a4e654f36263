"""A service asked to stop exits even when Zenoh teardown blocks (a subscriber's undeclare waiting
on a callback, eclipse-zenoh/zenoh-python#434): ServiceFrame bounds its undeclares and close."""
from __future__ import annotations

import logging
import threading
import time

from binpick.service import frame as frame_module
from binpick.service.frame import ServiceFrame
from binpick.transport import ZenohSettings
from binpick.transport.session import run_bounded


class BlockingDeclaration:
    """Stands in for a Zenoh declaration whose undeclare never returns."""

    def __init__(self) -> None:
        self.entered = threading.Event()
        self.release = threading.Event()

    def undeclare(self) -> None:
        self.entered.set()
        self.release.wait()


def test_run_bounded_says_whether_the_action_finished():
    assert run_bounded(lambda: None, 1.0, "quick") is True
    gate = threading.Event()
    assert run_bounded(gate.wait, 0.1, "stuck") is False
    gate.set()


def test_a_blocking_undeclare_does_not_keep_the_service_from_exiting(monkeypatch, caplog):
    monkeypatch.setattr(frame_module, "TEARDOWN_TIMEOUT_S", 0.5)
    blocking = BlockingDeclaration()
    settings = ZenohSettings(mode="peer", connect=(), listen=("tcp/127.0.0.1:0",))
    started = time.monotonic()
    with caplog.at_level(logging.WARNING, logger="binpick.service.frame"):
        with ServiceFrame("stuckteardown", settings, cell="teardowncell", handle_signals=False) as frame:
            frame._declared.append(blocking)
    elapsed_s = time.monotonic() - started
    assert blocking.entered.is_set()
    assert elapsed_s < 5.0
    assert any("did not finish within" in r.getMessage() for r in caplog.records)
    blocking.release.set()
