"""Every Zenoh JSON5 file in deploy/ loads through ZenohSettings, and the layouts they describe route messages."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from binpick import keys
from binpick.launch.probe import probe_wrench
from binpick.transport import AliveWatcher, TypedPublisher, TypedSubscriber, ZenohSettings, close_session, declare_alive, open_session

from conftest import REPO, free_port
from support.probes import wait_until

ZENOH = REPO / "deploy" / "zenoh"
SHIPPED = sorted(ZENOH.glob("**/*.json5"))
# file -> (mode, gossip enabled) as the file states them
EXPECTED = {
    "peer.json5": ("peer", True),
    "client.json5": ("client", None),
    "router.json5": ("router", True),
    "two_host/local_peer.json5": ("peer", False),
    "two_host/vision_router.json5": ("router", False),
    "two_host/realtime_router.json5": ("router", False),
}


def _name(path: Path) -> str:
    return path.relative_to(ZENOH).as_posix()


def _get(config, path: str):
    return json.loads(config.get_json(path))


def test_every_shipped_file_is_listed():
    assert {_name(p) for p in SHIPPED} == set(EXPECTED)


@pytest.mark.parametrize("path", SHIPPED, ids=_name)
def test_zenoh_settings_load_each_file_and_keep_what_it_says(path):
    mode, gossip = EXPECTED[_name(path)]
    config = ZenohSettings(mode=mode, config_file=path, connect=(), listen=()).to_config()
    assert _get(config, "mode") == mode
    assert _get(config, "scouting/multicast/enabled") is False
    if gossip is not None:
        assert _get(config, "scouting/gossip/enabled") is gossip
    # endpoints come from the file unless overridden
    raw = path.read_text()
    for endpoint in _get(config, "connect/endpoints"):
        assert endpoint in raw
    # explicit settings override the file
    overridden = ZenohSettings(mode=mode, config_file=path, connect=("tcp/127.0.0.1:7999",), listen=("tcp/127.0.0.1:7998",)).to_config()
    assert _get(overridden, "connect/endpoints") == ["tcp/127.0.0.1:7999"]
    if mode != "client":
        assert _get(overridden, "listen/endpoints") == ["tcp/127.0.0.1:7998"]


def _exchange(pub_session, sub_session, cell: str, n: int = 20) -> list[int]:
    """Publish n wrenches from one session once the other's subscriber is known; return the seqs received."""
    sub = TypedSubscriber(sub_session, keys.JR3_WRENCH.key(cell), keys.JR3_WRENCH)
    token = declare_alive(sub_session, "listener", cell)
    watcher = AliveWatcher(pub_session, cell)
    assert watcher.wait_for({"listener"}, timeout_s=10.0), "the subscriber's session is not reachable"
    pub = TypedPublisher(pub_session, keys.JR3_WRENCH, cell)
    for i in range(n):
        pub.put(probe_wrench(i))
    got = []
    while len(got) < n:
        r = sub.get(timeout_s=5.0)
        if r is None:
            break
        got.append(r.seq)
    for item in (pub, watcher, sub, token):
        item.undeclare()
    return got


def test_single_host_router_peer_and_client_files_route_between_each_other():
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(ZenohSettings(mode="router", config_file=ZENOH / "router.json5", connect=(), listen=(endpoint,)))
    peer = open_session(ZenohSettings(mode="peer", config_file=ZENOH / "peer.json5", connect=(endpoint,)))
    client = open_session(ZenohSettings(mode="client", config_file=ZENOH / "client.json5", connect=(endpoint,)))
    try:
        assert _exchange(peer, client, "cfg1") == list(range(20))
        assert _exchange(client, peer, "cfg2") == list(range(20))
    finally:
        for session in (client, peer, router):
            close_session(session)


def test_two_host_layout_on_loopback_routes_router_to_router():
    """Both hosts' routers on this machine: each host's peer reaches the other's only through the routers."""
    vision_ep, realtime_ep = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    two = ZENOH / "two_host"
    vision_router = open_session(ZenohSettings(mode="router", config_file=two / "vision_router.json5", connect=(), listen=(vision_ep,)))
    realtime_router = open_session(ZenohSettings(mode="router", config_file=two / "realtime_router.json5",
                                                 connect=(vision_ep,), listen=(realtime_ep,)))
    vision_peer = open_session(ZenohSettings(mode="peer", config_file=two / "local_peer.json5", connect=(vision_ep,)))
    realtime_peer = open_session(ZenohSettings(mode="peer", config_file=two / "local_peer.json5", connect=(realtime_ep,)))
    try:
        assert _exchange(realtime_peer, vision_peer, "cfg3") == list(range(20))
        assert _exchange(vision_peer, realtime_peer, "cfg4") == list(range(20))
        # the peers never linked to each other directly: gossip is off in local_peer.json5
        vision_zid = str(vision_peer.info.zid())
        assert vision_zid not in {str(z) for z in realtime_peer.info.peers_zid()}
        assert wait_until(lambda: len(list(realtime_peer.info.routers_zid())) == 1, 2.0)
    finally:
        for session in (realtime_peer, vision_peer, realtime_router, vision_router):
            close_session(session)
