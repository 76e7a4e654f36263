"""Pull subscribers (the controller's 500 Hz sensor streams): samples wait in Zenoh's channel until
the reading thread takes them, in order; a malformed one is counted and read as None; a full ring
drops the oldest instead of blocking Zenoh; a thread blocked in recv() gets out when the session closes."""
from __future__ import annotations

import threading
import time

import pytest
import zenoh

from binpick import codec, keys
from binpick.launch.probe import probe_wrench
from binpick.transport import DropCounter, PullSubscriber, TypedPublisher, close_session, open_session

CELL = "pullcell"


def _wait_waiting(sub: PullSubscriber, publish, timeout_s: float = 10.0):
    """Publish until the first sample arrives (the route across the router is up); return it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        publish()
        time.sleep(0.05)
        got = sub.try_recv()
        if got is not False:
            return got
    pytest.fail("no sample reached the pull subscriber")


def test_samples_come_in_order_and_malformed_ones_are_counted(zenoh_router, peer_session, peer_settings):
    drops = DropCounter()
    sub = PullSubscriber(peer_session, keys.JR3_WRENCH.key(CELL), keys.JR3_WRENCH, drops=drops)
    pub_session = open_session(peer_settings)
    try:
        pub = TypedPublisher(pub_session, keys.JR3_WRENCH, CELL)
        _wait_waiting(sub, lambda: pub.put(probe_wrench(0)))
        time.sleep(0.2)
        while sub.try_recv() is not False:  # warm-up leftovers
            pass
        for step in range(1, 6):
            pub.put(probe_wrench(step))
        pub.put_raw(b"\x0a\xff\x01")  # a length prefix that runs past the end
        pub.put(probe_wrench(6))
        got = [sub.recv() for _ in range(7)]
        step_of = lambda n: probe_wrench(n).header.step
        assert [r.msg.header.step if r is not None else None for r in got] == [step_of(n) for n in range(1, 6)] + [None, step_of(6)]
        assert drops.total == 1 and sub.try_recv() is False
    finally:
        close_session(pub_session)


def test_a_full_ring_keeps_the_newest(zenoh_router, peer_session, peer_settings):
    sub = PullSubscriber(peer_session, keys.JR3_WRENCH.key(CELL) + "/ring", keys.JR3_WRENCH, capacity=4)
    pub_session = open_session(peer_settings)
    try:
        key = keys.JR3_WRENCH.key(CELL) + "/ring"
        publisher = pub_session.declare_publisher(key)
        _wait_waiting(sub, lambda: publisher.put(codec.encode(probe_wrench(0))))
        time.sleep(0.2)
        while sub.try_recv() is not False:
            pass
        for step in range(1, 11):
            publisher.put(codec.encode(probe_wrench(step)))
        time.sleep(0.5)  # all ten delivered into a ring of four
        steps = []
        while (r := sub.try_recv()) is not False:
            steps.append(r.msg.header.step)
        assert steps == [probe_wrench(n).header.step for n in (7, 8, 9, 10)]
    finally:
        close_session(pub_session)


def test_a_reader_blocked_in_recv_gets_out_when_the_session_closes(zenoh_router, peer_settings):
    session = open_session(peer_settings)
    sub = PullSubscriber(session, keys.JR3_WRENCH.key(CELL) + "/quiet", keys.JR3_WRENCH)
    outcome = []

    def reader():
        try:
            sub.recv()
            outcome.append("sample")
        except zenoh.ZError:
            outcome.append("closed")

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    time.sleep(0.2)
    close_session(session)
    t.join(timeout=5.0)
    assert outcome == ["closed"]
