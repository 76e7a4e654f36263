"""Secure Zenoh sessions: mutual TLS on every link, access control at the routers.

A service or tool is a TLS client of its router with its own identity's certificate and listens
on nothing (nobody can reach it except through the router and its rules). A router listens on
``tls/`` endpoints only, requires a certificate from the cell CA of everyone who connects
(``enable_mtls``) and enforces :func:`binpick.security.acl.access_control`.
"""
from __future__ import annotations

from pathlib import Path

from binpick.errors import ConfigError
from binpick.security.acl import access_control
from binpick.security.certs import Keystore
from binpick.transport.session import ZenohSettings

# a secure launcher waits this long for its router process to accept (it has just been started)
ROUTER_WAIT_MS = 30_000


def check_tls(endpoints: tuple[str, ...] | list[str], what: str) -> tuple[str, ...]:
    """``endpoints`` if every one is a ``tls/`` endpoint, else a ConfigError naming the first that is not."""
    for endpoint in endpoints:
        if not endpoint.startswith("tls/"):
            raise ConfigError(f"{what}: {endpoint!r} is not a tls/ endpoint; with a keystore every link is mutual TLS "
                              f"(e.g. tls/127.0.0.1:7447)")
    return tuple(endpoints)


def tls_section(store: Keystore, identity: str) -> dict:
    """``transport/link/tls``: this identity's pair on both sides of a link, the cell CA as the only root."""
    store.check(identity)
    key, cert = str(store.key(identity).resolve()), str(store.cert(identity).resolve())
    return {
        "root_ca_certificate": str(store.ca_cert.resolve()),
        "enable_mtls": True,                 # the other side must show a certificate of the cell CA too
        "verify_name_on_connect": True,      # and a router's must name the address we dialled
        "connect_private_key": key, "connect_certificate": cert,
        "listen_private_key": key, "listen_certificate": cert,
    }


def client_settings(keystore: Path | str, identity: str, connect: tuple[str, ...], wait_ms: int = 0) -> ZenohSettings:
    """A TLS client of the router(s) at ``connect``, listening on nothing.

    ``wait_ms``: keep trying to reach a router that is still starting (0: fail at once)."""
    store = Keystore(Path(keystore))
    extra: dict = {
        "transport/link/tls": tls_section(store, identity),
        "transport/link/protocols": ["tls"],  # no other link kind, whatever a config file says
        "listen/endpoints": [],
        "scouting/gossip/enabled": False,
    }
    if wait_ms:
        extra["connect/timeout_ms"] = wait_ms
        extra["connect/retry"] = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}
    return ZenohSettings(mode="client", connect=check_tls(connect, f"identity {identity}"), listen=(), extra=extra)


def peer_settings(keystore: Path | str, identity: str, connect: tuple[str, ...], listen: tuple[str, ...] = (),
                  mode: str = "cell") -> ZenohSettings:
    """A session with a direct mutual-TLS link besides its router: the real-time pair (the drives
    and the controller) talk straight to each other, so a command never waits for a router process
    on a 2-core machine. The session enforces the cell's access control itself (the same rules as
    the router, by certificate name), so a link to it is no way around them; it listens only on
    ``listen`` (its certificate must name that address) and links only to ``connect``."""
    store = Keystore(Path(keystore))
    extra: dict = {
        "transport/link/tls": tls_section(store, identity),
        "transport/link/protocols": ["tls"],
        "access_control": access_control(mode),
        "scouting/gossip/enabled": False,
        "listen/endpoints": list(listen),  # a peer's default would listen on every interface
    }
    return ZenohSettings(mode="peer", connect=check_tls(connect, f"identity {identity}"),
                         listen=check_tls(listen, f"identity {identity} listen") if listen else (), extra=extra)


def router_settings(keystore: Path | str, listen: tuple[str, ...], connect: tuple[str, ...] = (), mode: str = "cell") -> ZenohSettings:
    """The cell's router: listens on ``listen`` (tls/ only), links to the routers at ``connect``
    (another host's), and enforces the cell's access control (``mode``: ``cell`` or ``replay``)."""
    store = Keystore(Path(keystore))
    extra: dict = {
        "transport/link/tls": tls_section(store, "router"),
        "transport/link/protocols": ["tls"],
        "access_control": access_control(mode),
        "scouting/gossip/enabled": False,
    }
    if connect:
        # the other host's router may come up later, or the link between the hosts may drop: keep trying
        extra["connect/timeout_ms"] = -1
        extra["connect/exit_on_failure"] = False
    return ZenohSettings(mode="router", connect=check_tls(connect, "router connect") if connect else (),
                         listen=check_tls(listen, "router listen"), extra=extra)


def secure_deployment(spec: dict, keystore: Path | str, audit: bool = True) -> dict:
    """A deployment dict (binpick.launch) made secure: its own keystore (made at launch if missing),
    the router on the same port over tls/, every binpick service a TLS client with its own identity."""
    router = dict(spec.get("router", {}))
    endpoint = router.get("endpoint", "tcp/127.0.0.1:7447")
    if endpoint.startswith("tcp/"):
        endpoint = "tls/" + endpoint[len("tcp/"):]
    router["endpoint"] = endpoint
    router.pop("config", None)
    return {**spec, "router": router, "security": {"keystore": str(keystore), "audit": audit}}


def with_direct_link(spec: dict, endpoint: str, drives: str = "sim", controller: str = "controller") -> dict:
    """A secure deployment dict whose real-time pair links straight to each other: the drives listen
    on ``endpoint`` (tls/, an address their certificate names), the controller connects to it."""
    check_tls((endpoint,), "direct link")
    services = []
    for service in spec["services"]:
        if service["name"] == drives:
            service = {**service, "direct": {"listen": [endpoint]}}
        elif service["name"] == controller:
            service = {**service, "direct": {"connect": [endpoint]}}
        services.append(service)
    return {**spec, "services": services}


def router_config(keystore: Path | str, listen: tuple[str, ...], connect: tuple[str, ...] = (), mode: str = "cell") -> dict:
    """:func:`router_settings` as one Zenoh config object, for a file any Zenoh router reads
    (``zenohd -c FILE``, or ``binpick router --zenoh-config FILE`` without a keystore)."""
    return _as_config(router_settings(keystore, listen, connect, mode))


def client_config(keystore: Path | str, identity: str, connect: tuple[str, ...]) -> dict:
    """:func:`client_settings` as one Zenoh config object (``--zenoh-config FILE``)."""
    return _as_config(client_settings(keystore, identity, connect))


def _as_config(settings: ZenohSettings) -> dict:
    config: dict = {"mode": settings.mode, "listen": {"endpoints": list(settings.listen or ())},
                    "connect": {"endpoints": list(settings.connect or ())},
                    "scouting": {"multicast": {"enabled": False}}}
    for path, value in settings.extra.items():
        node = config
        *parents, leaf = path.split("/")
        for name in parents:
            node = node.setdefault(name, {})
        node[leaf] = value
    return config
