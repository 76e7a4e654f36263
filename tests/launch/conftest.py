"""Fixtures of the launcher tests."""
from __future__ import annotations

import pytest

from binpick.launch import Launcher

from support.probes import kill_if_alive


@pytest.fixture
def launched():
    """Launchers a test made; stopped, and their pids killed as a last resort, whatever happens."""
    made: list[Launcher] = []
    yield made
    for launcher in made:
        launcher.stop()
        kill_if_alive([pid for pids in launcher.pids().values() for pid in pids])
