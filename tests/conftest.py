"""Shared fixtures: a Zenoh router on a free loopback port, and a way to run binpick in a subprocess."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]
# Every property test draws from a fixed seed (the same examples on every run and machine);
# HYPOTHESIS_PROFILE=explore draws fresh ones (and keeps the failures found in .hypothesis/).
settings.register_profile("fixed", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "fixed"))
os.environ.setdefault("MUJOCO_GL", "egl")
# The client tools look for a running cell under runs/latest: never a developer's demo from a test.
os.environ["BINPICK_RUNS_DIR"] = str(Path(os.environ.get("TMPDIR", "/tmp")) / f"binpick-test-runs-{os.getpid()}")


def pytest_collection_modifyitems(config, items):
    """``long`` checks run only when asked (BINPICK_LONG_TESTS=1): scripts/test.sh stays under 10 minutes."""
    if os.environ.get("BINPICK_LONG_TESTS") == "1":
        return
    skip = pytest.mark.skip(reason="long check: set BINPICK_LONG_TESTS=1 to run it")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture
def zenoh_router():
    """A router-mode session in the test process; yields its endpoint for peers to connect to."""
    from binpick.transport import close_session, open_session, router_settings

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = open_session(router_settings(endpoint))
    yield endpoint
    close_session(session)


@pytest.fixture
def peer_settings(zenoh_router):
    from binpick.transport import ZenohSettings

    return ZenohSettings(connect=(zenoh_router,))


@pytest.fixture
def peer_session(peer_settings):
    from binpick.transport import close_session, open_session

    session = open_session(peer_settings)
    yield session
    close_session(session)


def binpick_cmd(*args: str) -> list[str]:
    """The command line of ``binpick ARGS`` run with this interpreter (no PATH lookup)."""
    return [sys.executable, "-m", "binpick.cli.main", *args]


def run_binpick(*args: str, timeout: float = 60, check: bool = True, **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(binpick_cmd(*args), capture_output=True, text=True, timeout=timeout, **kwargs)
    if check and result.returncode != 0:
        raise AssertionError(f"binpick {' '.join(args)} exited {result.returncode}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}")
    return result
