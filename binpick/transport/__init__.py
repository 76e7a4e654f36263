"""Zenoh transport: sessions, typed pub/sub, queryables and liveliness, all over the codecs."""
from binpick.transport.liveliness import AliveWatcher, alive_keys, alive_services, declare_alive
from binpick.transport.pubsub import DropCounter, PullSubscriber, Received, TypedPublisher, TypedSubscriber
from binpick.transport.queryable import LatestValue, QueryServer, get
from binpick.transport.session import ZenohSettings, close_session, open_session, router_settings

__all__ = [
    "AliveWatcher", "DropCounter", "LatestValue", "PullSubscriber", "QueryServer", "Received", "TypedPublisher", "TypedSubscriber",
    "ZenohSettings", "alive_keys", "alive_services", "close_session", "declare_alive", "get", "open_session", "router_settings",
]
