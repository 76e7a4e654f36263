"""The cell's access control, generated from keys.py, and what a router enforcing it lets through."""
from __future__ import annotations

import threading
import time

import pytest

from binpick import keys
from binpick.security import acl
from binpick.security.certs import init_keystore
from binpick.security.identities import IDENTITIES
from binpick.security.session import client_settings, router_settings
from binpick.transport import close_session, open_session
from tests.conftest import free_port

CELL = "cell0"


def test_every_topic_has_one_owner_as_the_issue_lists():
    table = acl.owners()
    assert set(table) == {t.suffix for t in keys.TOPICS}
    by_owner = lambda name: {s for s, o in table.items() if o == name}  # noqa: E731
    controller, sim, vision = by_owner("controller"), by_owner("sim"), by_owner("vision")
    assert {"robot/command", "gripper/command", "vision/request", "cycle/events"} <= controller
    # besides those: its estimates, and the frame tree and scene it draws for viewers
    assert all(s.startswith("estimation/") or s in ("tf", "scene")
               for s in controller - {"robot/command", "gripper/command", "vision/request", "cycle/events"})
    assert all(t.suffix in sim for t in keys.TOPICS if t.suffix.startswith(("sensors/", "sim/")))
    assert {"robot/state", "robot/joint_state", "gripper/state"} <= sim
    assert vision == {t.suffix for t in keys.TOPICS if t.suffix.startswith("vision/")} - {"vision/request"}
    assert set(table.values()) == {"sim", "controller", "vision"}   # recorder, viewer, evaluator, replay put nothing
    assert set(acl.owners("replay").values()) == {"replay"}


def test_a_topic_without_an_owner_is_an_error(monkeypatch):
    monkeypatch.setattr(keys, "TOPICS", keys.TOPICS + (keys.Topic("new/stream", keys.TOPICS[0].msg_type),))
    with pytest.raises(ValueError, match="new/stream"):
        acl.access_control()


def test_rules_are_default_deny_and_name_every_identity():
    section = acl.access_control()
    assert section["enabled"] and section["default_permission"] == "deny"
    assert {s["cert_common_names"][0] for s in section["subjects"]} == set(IDENTITIES)
    rules = {r["id"]: r for r in section["rules"]}
    for policy in section["policies"]:
        assert all(r in rules for r in policy["rules"])
    assert rules["put_controller"]["key_exprs"] == sorted(f"binpick/*/{s}" for s, o in acl.OWNERS.items() if o == "controller")
    assert "put_recorder" not in rules and "put_viewer" not in rules


@pytest.fixture(params=["cell"])
def secure_router(tmp_path, request):
    store = init_keystore(tmp_path / "ks")
    endpoint = f"tls/127.0.0.1:{free_port()}"
    router = open_session(router_settings(store.root, (endpoint,), mode=request.param))
    yield store, endpoint
    close_session(router)


@pytest.mark.parametrize("secure_router", ["cell", "replay"], indirect=True)
def test_the_router_delivers_only_the_owners_puts_and_withholds_truth_from_services(secure_router, request):
    store, endpoint = secure_router
    owners = acl.owners(request.node.callspec.params["secure_router"])
    received: list[tuple[str, bytes]] = []
    seen_by_vision: list[str] = []
    lock = threading.Lock()
    sessions = {name: open_session(client_settings(store.root, name, (endpoint,))) for name in IDENTITIES if name != "router"}
    # watchers of their own, or a session's own puts would reach its subscriber without the router
    watchers = {name: open_session(client_settings(store.root, name, (endpoint,))) for name in ("evaluator", "vision")}
    try:
        def on_sample(sample):
            with lock:
                received.append((str(sample.key_expr), bytes(sample.payload.to_bytes())))

        subs = [watchers["evaluator"].declare_subscriber(f"binpick/{CELL}/**", on_sample),
                watchers["vision"].declare_subscriber(f"binpick/{CELL}/**", lambda s: seen_by_vision.append(str(s.key_expr)))]
        time.sleep(0.5)  # the subscriptions reach every client (write-side filtering)
        for name, session in sessions.items():
            for topic in keys.TOPICS:
                session.put(topic.key(CELL), name.encode())
        deadline = time.monotonic() + 5.0
        expected = {(t.key(CELL), owners[t.suffix].encode()) for t in keys.TOPICS}
        while time.monotonic() < deadline and set(received) != expected:
            time.sleep(0.05)
        time.sleep(0.3)  # and nothing else comes after them
        assert set(received) == expected
        assert len(received) == len(keys.TOPICS)
        truth = {t.key(CELL) for t in keys.TOPICS if t.truth}
        assert seen_by_vision and not truth & set(seen_by_vision)
        for sub in subs:
            sub.undeclare()
    finally:
        for session in [*sessions.values(), *watchers.values()]:
            close_session(session)


def test_no_certificate_or_another_cas_certificate_cannot_connect(secure_router, tmp_path):
    store, endpoint = secure_router
    other = init_keystore(tmp_path / "other")
    from binpick.transport.session import ZenohSettings

    plain = ZenohSettings(mode="client", connect=(endpoint.replace("tls/", "tcp/"),), listen=())
    no_cert = ZenohSettings(mode="client", connect=(endpoint,), listen=(),
                            extra={"transport/link/tls/root_ca_certificate": str(store.ca_cert)})
    for settings in (plain, no_cert, client_settings(other.root, "controller", (endpoint,))):
        with pytest.raises(Exception, match="cannot open"):
            open_session(settings)


def test_a_router_config_file_enforces_the_same_rules(tmp_path):
    """The file ``binpick certs router-config`` writes (for zenohd) loads as a router config that
    refuses the viewer's command and passes the controller's."""
    store = init_keystore(tmp_path / "ks")
    endpoint = f"tls/127.0.0.1:{free_port()}"
    path = tmp_path / "router.json5"
    from tests.conftest import run_binpick
    from binpick.transport.session import ZenohSettings

    run_binpick("certs", "router-config", str(store.root), "--listen", endpoint, "-o", str(path))
    router = open_session(ZenohSettings(mode=None, connect=None, listen=None, config_file=path, multicast_scouting=None))
    sessions = {n: open_session(client_settings(store.root, n, (endpoint,))) for n in ("sim", "controller", "viewer")}
    got = []
    try:
        sub = sessions["sim"].declare_subscriber(keys.ROBOT_COMMAND.key(CELL), lambda s: got.append(s.payload.to_bytes()))
        time.sleep(0.5)
        sessions["viewer"].put(keys.ROBOT_COMMAND.key(CELL), b"viewer")
        sessions["controller"].put(keys.ROBOT_COMMAND.key(CELL), b"controller")
        deadline = time.monotonic() + 3
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
        sub.undeclare()
    finally:
        for s in sessions.values():
            close_session(s)
        close_session(router)
    assert got == [b"controller"]
