"""``binpick foxglove``: the cell, live, over the Foxglove WebSocket protocol (foxglove-sdk).

Read-only: the bridge subscribes and forwards; it publishes nothing into the cell and advertises no
client publishing, parameters or services to Foxglove. Every key of the key table but the emulator's
ground truth is a Foxglove channel named like the recorder's MCAP channel (the Zenoh key, e.g.
``binpick/cell0/tf``) with the same protobuf schema, so the layout in deploy/foxglove/ opens a recording and the live cell alike.
A key is subscribed in Zenoh only while a Foxglove client subscribes to it (the 500 Hz streams
cost nothing when nobody looks); a latest-value key (the scene, the footprints, the poses) is
fetched with a ``get`` when a client subscribes, so a late client still sees the scene. Messages
keep their sim-time stamps; log times are the wall clock at the bridge.
"""
from __future__ import annotations

import argparse
import logging
import queue
import sys
import threading
import time

import foxglove
import zenoh

from binpick import keys
from binpick.errors import BinpickError
from binpick.service.frame import add_common_args, settings_from_args
from binpick.transport import close_session, get, open_session
from services.recorder.schema import protobuf_schema

log = logging.getLogger("binpick.foxglove")

LATEST_DELAY_S = 0.3  # after a subscription, before its latest value is sent (the server registers it first)


def bridged_topics() -> list[keys.Topic]:
    """The keys the bridge offers: the whole table but the emulator's ground truth (evaluators only)."""
    return [t for t in keys.TOPICS if not t.truth]


class _Listener:
    """Hands subscribe/unsubscribe events from the server's thread to the bridge's own."""

    def __init__(self, events: queue.SimpleQueue):
        self.events = events

    def on_subscribe(self, client, channel) -> None:
        self.events.put(("subscribe", channel.topic))

    def on_unsubscribe(self, client, channel) -> None:
        self.events.put(("unsubscribe", channel.topic))


class FoxgloveBridge:
    """Forwards the cell's keys on ``session`` to a Foxglove WebSocket server on host:port (0: any free port)."""

    def __init__(self, session: zenoh.Session, cell: str, host: str = "127.0.0.1", port: int = 8765,
                 topics: list[keys.Topic] | None = None):
        self.session = session
        self.cell = cell
        self.context = foxglove.Context()
        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self.channels: dict[str, foxglove.Channel] = {}
        self.topics: dict[str, keys.Topic] = {}
        for topic in topics or bridged_topics():
            key = topic.key(cell)
            spec = protobuf_schema(topic.msg_type)
            self.channels[key] = foxglove.Channel(key, message_encoding="protobuf", context=self.context,
                                                  schema=foxglove.Schema(name=spec.name, encoding=spec.encoding, data=spec.data))
            self.topics[key] = topic
        self._subscribers: dict[str, zenoh.Subscriber] = {}
        self._idle = threading.Event()  # set while serve() is not running: close() waits for it
        self._idle.set()
        self._clients: dict[str, int] = {}
        self.forwarded: dict[str, int] = {key: 0 for key in self.channels}
        self.server = foxglove.start_server(name=f"binpick {cell}", host=host, port=port, context=self.context,
                                            server_listener=_Listener(self._events), capabilities=[])
        self.port = self.server.port

    def _forwarder(self, key: str):
        channel = self.channels[key]
        counts = self.forwarded

        def on_sample(sample: zenoh.Sample) -> None:
            channel.log(sample.payload.to_bytes(), log_time=time.time_ns())
            counts[key] += 1

        return on_sample

    def _subscribe(self, key: str) -> None:
        self._clients[key] = self._clients.get(key, 0) + 1
        if key in self._subscribers:
            return
        self._subscribers[key] = self.session.declare_subscriber(key, self._forwarder(key))
        log.info("forwarding %s", key)

    def _send_latest(self, key: str) -> None:
        """A latest-value key's current value, for a client that came after it was sent (the scene is
        sent once); asked for a moment after the subscription, once the server delivers to it."""
        if not self._clients.get(key):
            return
        for reply in get(self.session, key, timeout_s=1.0):
            if reply.ok is not None:
                self.channels[key].log(reply.ok.payload.to_bytes(), log_time=time.time_ns())
                self.forwarded[key] += 1

    def _unsubscribe(self, key: str) -> None:
        self._clients[key] = max(0, self._clients.get(key, 0) - 1)
        if self._clients[key] == 0 and key in self._subscribers:
            sub = self._subscribers.pop(key)
            for _ in range(50):
                try:
                    sub.undeclare()
                    break
                except RuntimeError:  # its callback is running on a Zenoh thread right now
                    time.sleep(0.01)
            log.info("stopped forwarding %s", key)

    def serve(self, stop: threading.Event) -> None:
        """Handle clients' subscriptions until ``stop`` is set."""
        latest_due: list[tuple[float, str]] = []
        self._idle.clear()
        try:
            self._serve(stop, latest_due)
        finally:
            self._idle.set()

    def _serve(self, stop: threading.Event, latest_due: list[tuple[float, str]]) -> None:
        while not stop.is_set():
            now = time.monotonic()
            for due, key in [d for d in latest_due if d[0] <= now]:
                latest_due.remove((due, key))
                self._send_latest(key)
            try:
                what, key = self._events.get(timeout=0.05 if latest_due else 0.2)
            except queue.Empty:
                continue
            if key not in self.channels:
                continue
            if what == "subscribe":
                self._subscribe(key)
                if self.topics[key].latest:
                    latest_due.append((time.monotonic() + LATEST_DELAY_S, key))
            else:
                self._unsubscribe(key)

    def close(self) -> None:
        """Stop serving; call after setting serve()'s stop event (it waits for serve() to return)."""
        self._idle.wait(timeout=2.0)
        for sub in list(self._subscribers.values()):
            try:
                sub.undeclare()
            except Exception:
                pass
        self._subscribers.clear()
        self.server.stop()


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick foxglove", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--host", default="127.0.0.1", help="address the WebSocket server binds to (default: %(default)s)")
    parser.add_argument("--port", type=int, default=8765, help="WebSocket port, 0 for any free one (default: %(default)s)")
    add_common_args(parser)
    parser.set_defaults(zenoh_mode="client", identity="viewer")  # a viewer: through the router, never a peer of the 2 ms loop
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    import signal

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    session = open_session(settings_from_args(args))
    try:
        try:
            bridge = FoxgloveBridge(session, args.cell, args.host, args.port, bridged_topics())
        except RuntimeError as exc:  # the port is taken, say
            raise BinpickError(f"cannot start the Foxglove WebSocket server on {args.host}:{args.port}: {exc}") from exc
        # one line a launcher or a test can read: where to point Foxglove
        print(f"binpick foxglove: serving {args.cell} on ws://{args.host}:{bridge.port}", flush=True)
        try:
            bridge.serve(stop)
        finally:
            bridge.close()
    finally:
        close_session(session)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
