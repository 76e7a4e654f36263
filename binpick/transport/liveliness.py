"""Liveliness: each service declares a token; anyone can list or watch who is alive."""
from __future__ import annotations

import threading
from collections.abc import Callable

import zenoh

from binpick import keys


def declare_alive(session: zenoh.Session, service: str, cell: str = keys.DEFAULT_CELL) -> zenoh.LivelinessToken:
    return session.liveliness().declare_token(keys.liveliness_key(service, cell))


def alive_services(session: zenoh.Session, cell: str = keys.DEFAULT_CELL, timeout_s: float = 1.0) -> list[str]:
    """Names of the services whose liveliness token is visible now, sorted."""
    names = set()
    for reply in session.liveliness().get(keys.liveliness_pattern(cell), timeout=timeout_s):
        if reply.ok is not None:
            names.add(keys.service_of_liveliness_key(str(reply.ok.key_expr)))
    return sorted(names)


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
