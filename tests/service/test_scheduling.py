"""Real-time scheduling of a service process: ``--rt-priority`` puts it and every thread it starts
under SCHED_FIFO, or warns and runs as an ordinary process where the kernel refuses."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from binpick.service.frame import apply_realtime_priority

_CHILD = """
import logging, os, sys, threading
logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(levelname)s %(message)s")
from binpick.service.frame import apply_realtime_priority, leave_realtime_priority
apply_realtime_priority(7)
seen = {}
t = threading.Thread(target=lambda: seen.update(policy=os.sched_getscheduler(0), priority=os.sched_getparam(0).sched_priority))
t.start(); t.join()
print("thread", seen["policy"] == os.SCHED_FIFO, seen["priority"])
leave_realtime_priority()
print("after leaving", os.sched_getscheduler(0) == os.SCHED_OTHER)
"""


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="Linux scheduling API")
def test_rt_priority_reaches_threads_started_later_or_warns():
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=30, check=True).stdout
    if "cannot run under SCHED_FIFO" in out:  # no CAP_SYS_NICE here: a clear warning, and the service still runs
        assert "thread False 0" in out
    else:
        assert "SCHED_FIFO priority 7" in out
        assert "thread True 7" in out  # a thread started after the switch (Zenoh's, a callback's) inherits it
    assert "after leaving True" in out  # a helper process (the depth renderer) goes back to the ordinary scheduler


@pytest.mark.parametrize("priority", [0, 100, -3])
def test_rt_priority_out_of_range_is_a_clear_error(priority):
    with pytest.raises(SystemExit, match="1..99"):
        apply_realtime_priority(priority)


_NICE_CHILD = """
import logging, sys
logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(levelname)s %(message)s")
from binpick.service.frame import apply_niceness
apply_niceness(7)
print("group", open("/proc/self/autogroup").read().split()[-1])
"""


@pytest.mark.skipif(not os.path.exists("/proc/self/autogroup"), reason="a kernel with autogroups")
def test_niceness_also_sets_the_autogroup_of_a_service_in_its_own_session():
    # The launcher starts each service in a session (and so an autogroup) of its own; there a process
    # niceness alone weighs against nothing, the group's is what the scheduler compares.
    with open("/proc/sys/kernel/sched_autogroup_enabled") as f:
        if f.read().strip() != "1":
            pytest.skip("autogroups are off")
    out = subprocess.run([sys.executable, "-c", _NICE_CHILD], capture_output=True, text=True, timeout=30, check=True,
                         start_new_session=True).stdout
    assert "niceness 7" in out
    assert "autogroup niceness 7" in out
    assert "group 7" in out
