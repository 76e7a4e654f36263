"""Pub/sub between processes: a child publishes N typed messages, this process receives all, in order."""
from __future__ import annotations

from binpick import keys
from binpick.launch.probe import probe_wrench
from binpick.transport import TypedSubscriber, declare_alive

from support.probes import probe_cmd, running

CELL = "pubsub"
N = 300


def test_child_publishes_n_wrenches_received_in_order_with_seq(zenoh_router, peer_session):
    sub = TypedSubscriber(peer_session, keys.JR3_WRENCH.key(CELL), keys.JR3_WRENCH)
    # The token goes out after the subscriber on the same session: once the child sees it, it
    # knows the subscriber too, so nothing it publishes is sent before anyone listens.
    token = declare_alive(peer_session, "pubsub-test", CELL)
    with running(probe_cmd("publisher", zenoh_router, CELL, "--publish", str(N), "--rate", "1000",
                           "--wait-alive", "pubsub-test", "--exit-after-publish")) as child:
        received = []
        while len(received) < N:
            r = sub.get(timeout_s=10.0)
            assert r is not None, f"only {len(received)} of {N} wrenches arrived; child output:\n{child.stdout.read() if child.poll() is not None else ''}"
            received.append(r)
        assert child.wait(timeout=10) == 0
    token.undeclare()
    sub.undeclare()

    assert [r.seq for r in received] == list(range(N))          # attachment sequence
    assert [r.msg.header.seq for r in received] == list(range(N))  # header sequence
    for i, r in enumerate(received):
        expected = probe_wrench(i)
        expected.header.seq = i
        assert r.msg == expected
        assert r.key == keys.JR3_WRENCH.key(CELL)
    assert sub.drops.total == 0
    assert sub.get(timeout_s=0.2) is None  # nothing more, nothing twice
