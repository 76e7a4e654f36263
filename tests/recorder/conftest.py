import pytest

from .procs import kill_leftovers


@pytest.fixture(autouse=True)
def _no_process_outlives_its_test():
    """A recorder or traffic process a failed test left running would load the rest of the suite."""
    yield
    kill_leftovers()
