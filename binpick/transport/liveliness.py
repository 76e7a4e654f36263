"""Liveliness: each service declares a token; anyone can list or watch who is alive."""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

import zenoh

from binpick import keys
from binpick.transport.session import wait_connected


def declare_alive(session: zenoh.Session, service: str, cell: str = keys.DEFAULT_CELL) -> zenoh.LivelinessToken:
    return session.liveliness().declare_token(keys.liveliness_key(service, cell))


def alive_keys(session: zenoh.Session, pattern: str, timeout_s: float = 1.0,
               wanted: Callable[[str], bool] | None = None) -> list[str]:
    """Liveliness keys matching ``pattern`` (and ``wanted``) visible now, sorted; waits up to
    ``timeout_s`` for any (the session's own tokens answer at once: ``wanted`` leaves them out)."""
    # a session opens before it has connected, and for some milliseconds after connecting its routes
    # are not yet known: a query then reaches nobody and returns at once, empty. So ask again until
    # someone answers or the window has passed (measured under load: up to ~40 queries, ~1 ms each).
    deadline = time.monotonic() + timeout_s
    found: set[str] = set()
    if not wait_connected(session, timeout_s):
        return []
    while True:
        for reply in session.liveliness().get(pattern, timeout=max(0.05, deadline - time.monotonic())):
            if reply.ok is not None and (wanted is None or wanted(str(reply.ok.key_expr))):
                found.add(str(reply.ok.key_expr))
        if found or time.monotonic() >= deadline:
            return sorted(found)
        time.sleep(0.02)


def alive_services(session: zenoh.Session, cell: str = keys.DEFAULT_CELL, timeout_s: float = 1.0) -> list[str]:
    """Names of the services whose liveliness token is visible now, sorted."""
    return sorted({keys.service_of_liveliness_key(k) for k in alive_keys(session, keys.liveliness_pattern(cell), timeout_s)})


class AliveWatcher:
    """Tracks tokens appearing and vanishing (a dead service's token vanishes with its session)."""

    def __init__(self, session: zenoh.Session, cell: str = keys.DEFAULT_CELL, on_change: Callable[[str, bool], None] | None = None):
        self._lock = threading.Lock()
        self._alive: set[str] = set()
        self._changed = threading.Condition(self._lock)
        self._on_change = on_change
        self._subscriber = session.liveliness().declare_subscriber(keys.liveliness_pattern(cell), self._callback, history=True)

    def _callback(self, sample: zenoh.Sample) -> None:
        name = keys.service_of_liveliness_key(str(sample.key_expr))
        up = sample.kind == zenoh.SampleKind.PUT
        with self._changed:
            (self._alive.add if up else self._alive.discard)(name)
            self._changed.notify_all()
        if self._on_change is not None:
            self._on_change(name, up)

    def alive(self) -> set[str]:
        with self._lock:
            return set(self._alive)

    def wait_for(self, names: set[str], timeout_s: float) -> bool:
        """Block (never on Zenoh's thread) until all ``names`` are alive; False on timeout."""
        with self._changed:
            return self._changed.wait_for(lambda: names <= self._alive, timeout=timeout_s)

    def undeclare(self) -> None:
        self._subscriber.undeclare()
