"""Refusals counted from Zenoh's own log lines (the format zenoh 1.10's access control writes)."""
from __future__ import annotations

from binpick.security.audit import RefusalAudit

ZID_V, ZID_S = "4ad4d9a14c174d81dc7a112c537a0698", "43a2a3af3a429f68d4a151ead21d1677"
AC = "TRACE rx-1 ThreadId(10) zenoh::net::routing::interceptor::access_control: "


def test_refused_puts_are_counted_by_identity_kind_and_key():
    seen = []
    audit = RefusalAudit(on_first=seen.append)
    line = f"{AC}{ZID_V} on Interface(lo)+CertCommonName(viewer)+Transport(Tls)+{ZID_V} is unauthorized to Put (ingress) on binpick/cell0/robot/command"
    for _ in range(3):
        assert audit.feed(line)
    # a cached decision names only the zid: the name comes from the first line
    assert audit.feed(f"{AC}Using cached result: {ZID_V} is unauthorized to Put (ingress) on binpick/cell0/robot/command")
    assert audit.refusals[("viewer", "put", "ingress", "binpick/cell0/robot/command")] == 4
    assert audit.counters()["refused"] == 4
    assert seen == ["refused viewer: put (ingress) on binpick/cell0/robot/command"]


def test_filling_a_permission_cache_is_not_a_refusal():
    audit = RefusalAudit()
    audit.feed(f"{AC}ACL (ingress): caching permissions for `binpick/cell0/robot/command` ...")
    for kind in ("Query", "Reply", "Delete", "Declare/Undeclare Queryable"):
        assert not audit.feed(f"{AC}{ZID_S} on Interface(lo)+CertCommonName(sim)+Transport(Tls)+{ZID_S} is unauthorized to {kind} (ingress) on binpick/cell0/robot/command")
    # the next message on that thread is a real decision again
    assert audit.feed(f"{AC}Using cached result: {ZID_S} is unauthorized to Put (ingress) on binpick/cell0/robot/command")
    assert audit.total() == 1


def test_refused_tls_handshakes_are_counted_by_reason():
    audit = RefusalAudit()
    audit.feed(" WARN acc-0 ThreadId(05) zenoh_link_tls::unicast: peer sent no certificates. Hint: increase the system open file limit.")
    audit.feed(" WARN acc-0 ThreadId(05) zenoh_link_tls::unicast: invalid peer certificate: UnknownIssuer. Hint: increase the system open file limit.")
    assert audit.counters()["refused_links"] == 2
    assert audit.links_refused["peer sent no certificates"] == 1
