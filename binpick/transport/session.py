"""Zenoh session configuration: the one place that turns settings into a ``zenoh.Config``.

Embedded default: a peer on loopback, multicast scouting off, connecting to the cell's router
endpoint (a Python session opened in router mode, see :func:`router_settings`). Other layouts
(client, router, two hosts) come from JSON5 files in ``deploy/zenoh/``.
"""
from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import zenoh

from binpick.errors import ConfigError

DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"


@dataclass(frozen=True)
class ZenohSettings:
    """What a session needs: a JSON5 file (optional) plus explicit overrides on top of it."""

    mode: str | None = "peer"                    # None: the config file's (peer without a file)
    connect: tuple[str, ...] | None = (DEFAULT_ROUTER_ENDPOINT,)  # None: the config file's
    listen: tuple[str, ...] | None = ("tcp/127.0.0.1:0",)        # None: the config file's
    config_file: Path | None = None
    multicast_scouting: bool | None = False       # None: the config file's
    extra: dict = field(default_factory=dict)  # further "path": value pairs, e.g. {"transport/shared_memory/enabled": false}

    def with_router(self, endpoint: str) -> "ZenohSettings":
        return replace(self, connect=(endpoint,))

    def to_config(self) -> zenoh.Config:
        if self.mode is not None and self.mode not in ("peer", "client", "router"):
            raise ConfigError(f"zenoh mode must be peer, client or router, not {self.mode!r}")
        if self.config_file is not None:
            path = Path(self.config_file)
            if not path.is_file():
                raise ConfigError(f"zenoh config file {path} does not exist")
            try:
                config = zenoh.Config.from_file(str(path))
            except Exception as exc:  # zenoh raises its own ZError with the parser's message
                raise ConfigError(f"zenoh config file {path}: {exc}") from exc
        else:
            config = zenoh.Config()
        from_file = self.config_file is not None
        mode = self.mode if self.mode is not None or from_file else "peer"
        if mode is not None:
            config.insert_json5("mode", json.dumps(mode))
        if self.multicast_scouting is not None or not from_file:
            config.insert_json5("scouting/multicast/enabled", json.dumps(bool(self.multicast_scouting)))
        if self.connect:
            config.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        if self.listen and mode != "client":
            config.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        for path, value in self.extra.items():
            config.insert_json5(path, json.dumps(value))
        if _waits_for_nothing(config):
            # A router's open sleeps scouting/delay (500 ms unless set) after connecting to its
            # connect endpoints, for those links and multicast-scouted ones to settle. A router with
            # neither, the cell's own, has nothing to wait for: it opens at once.
            config.insert_json5("scouting/delay", "0")
        return config


def _waits_for_nothing(config: zenoh.Config) -> bool:
    """A router with no connect endpoint, multicast scouting off and no scouting/delay of its own."""
    read = lambda path: json.loads(config.get_json(path))  # noqa: E731
    endpoints = read("connect/endpoints")
    if isinstance(endpoints, dict):  # per-mode lists: {"router": [...], "peer": [...]}
        endpoints = [e for v in endpoints.values() for e in (v or [])]
    return (read("mode") == "router" and not endpoints and read("scouting/multicast/enabled") is False
            and read("scouting/delay") is None)


def router_settings(endpoint: str = DEFAULT_ROUTER_ENDPOINT) -> ZenohSettings:
    """A router-mode session that listens on ``endpoint`` and routes between the cell's peers."""
    return ZenohSettings(mode="router", connect=(), listen=(endpoint,))


def open_session(settings: ZenohSettings | None = None) -> zenoh.Session:
    settings = settings or ZenohSettings()
    try:
        return zenoh.open(settings.to_config())
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(f"cannot open a zenoh {settings.mode} session ({settings.connect or settings.listen}): {exc}") from exc


def wait_connected(session: zenoh.Session, timeout_s: float) -> bool:
    """Until the session has linked to a router or a peer (it opens before it has); False on timeout."""
    deadline = time.monotonic() + timeout_s
    while not (list(session.info.routers_zid()) or list(session.info.peers_zid())):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.02)
    return True


def run_bounded(action: Callable[[], None], timeout_s: float, name: str) -> bool:
    """Run ``action`` on a daemon thread and wait at most ``timeout_s`` for it; True if it finished.

    Zenoh teardown can block (a subscriber's undeclare or a session's close waiting on a callback,
    eclipse-zenoh/zenoh-python#434): a process asked to stop must still stop."""
    done = threading.Event()

    def _run() -> None:
        try:
            action()
        finally:
            done.set()

    threading.Thread(target=_run, name=name, daemon=True).start()
    return done.wait(timeout_s)


def close_session(session: zenoh.Session, timeout_s: float = 3.0) -> bool:
    """Close ``session`` without letting a stuck close hang the process; True if it closed in time."""
    return run_bounded(session.close, timeout_s, "zenoh-close")
