"""Queryables served from a thread of their own, never from inside a Zenoh callback."""
from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable

import zenoh

from binpick import codec
from binpick.transport.pubsub import TypedPublisher

log = logging.getLogger(__name__)

Reply = tuple[str, bytes, bytes | None]  # key, payload, attachment


class QueryServer:
    """Answers ``get`` on ``key_expr`` with what ``answer(query)`` returns, from a worker thread."""

    def __init__(self, session: zenoh.Session, key_expr: str, answer: Callable[[zenoh.Query], Iterable[Reply]], complete: bool = True):
        self.key_expr = key_expr
        self._answer = answer
        self._queryable = session.declare_queryable(key_expr, zenoh.handlers.FifoChannel(64), complete=complete)
        self._thread = threading.Thread(target=self._serve, name=f"query:{key_expr}", daemon=True)
        self.answered = 0
        self._thread.start()

    def _serve(self) -> None:
        while True:
            try:
                query = self._queryable.recv()
            except Exception:  # channel closed: the queryable was undeclared or the session closed
                return
            try:
                for key, payload, attachment in self._answer(query):
                    query.reply(key, payload, encoding=zenoh.Encoding.APPLICATION_PROTOBUF, attachment=attachment)
                self.answered += 1
            except Exception as exc:
                log.exception("answering %s failed", query.selector)
                try:
                    query.reply_err(str(exc))
                except Exception:
                    pass
            finally:
                query.drop()

    def undeclare(self) -> None:
        # No join here: the worker sits in recv() until the session closes its channel (see join).
        try:
            self._queryable.undeclare()
        except Exception:
            pass

    def join(self, timeout_s: float = 1.0) -> None:
        """After the session is closed: wait for the worker to leave recv(), so no thread is still
        inside Zenoh when the interpreter exits."""
        self._thread.join(timeout_s)


class LatestValue:
    """The latest message a publisher sent answers a ``get`` on its key (pose keys, states)."""

    def __init__(self, session: zenoh.Session, publisher: TypedPublisher):
        self._publisher = publisher
        self._server = QueryServer(session, publisher.key, self._answer)

    def _answer(self, _query: zenoh.Query) -> list[Reply]:
        payload = self._publisher.latest
        if payload is None:
            return []
        return [(self._publisher.key, payload, codec.Attachment(0, 0).to_bytes())]

    def undeclare(self) -> None:
        self._server.undeclare()

    def join(self, timeout_s: float = 1.0) -> None:
        self._server.join(timeout_s)


def get(session: zenoh.Session, selector: str, timeout_s: float = 2.0, payload: bytes | None = None) -> list[zenoh.Reply]:
    """All replies to ``selector`` within ``timeout_s``."""
    kwargs = {"timeout": timeout_s}
    if payload is not None:
        kwargs["payload"] = payload
    return list(session.get(selector, **kwargs))
