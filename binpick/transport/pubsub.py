"""Typed publishers and subscribers over the codecs.

Subscribers decode inside the Zenoh callback (cheap, never blocking, never calling Zenoh) and hand
messages to a queue or to a non-blocking user callback; payloads that do not decode, break their
type's contract or come out of their sender's order are counted by key and reason, logged once
per key and dropped.
"""
from __future__ import annotations

import hashlib
import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import zenoh
from google.protobuf.message import Message

from binpick import codec, keys
from binpick.errors import MalformedMessage

log = logging.getLogger(__name__)

# Not express: the emulator's six messages of one step then share a batch. `binpick bench express`
# measured batched against express on that pattern (2 subscriber processes): 35 vs 51 us of CPU
# per put and lower latency too (p50 206 vs 232 us, p99 532 vs 819 us), so priority, not express,
# is what keeps the 500 Hz streams ahead of depth frames.
_QOS = {
    keys.Delivery.LARGE: dict(congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.DATA, express=False),
    keys.Delivery.CONTROL: dict(congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.REAL_TIME, express=False),
    keys.Delivery.EVENT: dict(congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.INTERACTIVE_HIGH, express=False),
}


def qos(delivery: keys.Delivery) -> dict:
    return dict(_QOS[delivery])


@dataclass(frozen=True)
class Received:
    """A decoded sample with what travelled beside it."""

    key: str
    msg: Message
    seq: int | None
    send_wall_ns: int | None
    receive_wall_ns: int
    payload: bytes
    new_stream: bool = False  # the first sample of a sender that replaced another on this key (a restart)
    sender: int | None = None  # the publisher's id from the attachment (None: no attachment; 0: not known)


class TypedPublisher:
    """Publishes one topic; owns the sequence number that goes in the header and the attachment."""

    def __init__(self, session: zenoh.Session, topic: keys.Topic, cell: str = keys.DEFAULT_CELL, key: str | None = None):
        self.topic = topic
        self.key = key or topic.key(cell)
        self._publisher = session.declare_publisher(self.key, encoding=zenoh.Encoding.APPLICATION_PROTOBUF, **qos(topic.delivery))
        # receivers keep each sender's sequence apart: a restarted publisher is a new stream, not a reordering
        self.sender = sender_id(str(self._publisher.id))
        self._seq = 0
        self._lock = threading.Lock()
        self.latest: bytes | None = None

    def put(self, msg: Message) -> int:
        """Publish ``msg``; returns the sequence number it went out with."""
        if not isinstance(msg, self.topic.msg_type):
            raise TypeError(f"{self.key} carries {self.topic.msg_type.DESCRIPTOR.full_name}, not {msg.DESCRIPTOR.full_name}")
        with self._lock:
            seq = self._seq
            self._seq += 1
        if "header" in msg.DESCRIPTOR.fields_by_name:
            msg.header.seq = seq
        payload = codec.encode(msg)
        self.latest = payload
        self._publisher.put(payload, attachment=codec.Attachment(seq, time.time_ns(), self.sender).to_bytes())
        return seq

    def put_raw(self, payload: bytes, attachment: bytes | None = None) -> None:
        """Republish bytes exactly as recorded (replay): no re-encoding, no new sequence number."""
        self.latest = payload
        self._publisher.put(payload, attachment=attachment)

    @property
    def has_subscribers(self) -> bool:
        """True while some subscriber matches this key."""
        return bool(self._publisher.matching_status.matching)

    def undeclare(self) -> None:
        self._publisher.undeclare()


def sender_id(entity_id: str) -> int:
    """64 nonzero bits naming a publisher (from its Zenoh entity id: session id and entity number)."""
    return int.from_bytes(hashlib.blake2b(entity_id.encode(), digest_size=8).digest(), "little") or 1


class DropCounter:
    """Counts rejected payloads per key and per reason, and senders restarted per key; logs the
    first rejection of each key so a log is not flooded."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.by_key: dict[str, int] = {}
        self.by_reason: dict[str, int] = {}
        self.restarts_by_key: dict[str, int] = {}

    def add(self, key: str, text: str, reason: str = "malformed") -> None:
        with self._lock:
            n = self.by_key.get(key, 0)
            self.by_key[key] = n + 1
            self.by_reason[reason] = self.by_reason.get(reason, 0) + 1
        if n == 0:
            log.warning("dropped malformed message on %s (%s): %s", key, reason, text)

    def restarted(self, key: str) -> None:
        with self._lock:
            self.restarts_by_key[key] = self.restarts_by_key.get(key, 0) + 1
        log.info("a new sender on %s: a new stream", key)

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self.by_key.values())

    def counters(self) -> dict[str, int]:
        """What a service answers on its stats key."""
        with self._lock:
            out = {f"dropped_malformed/{k}": v for k, v in self.by_key.items()}
            out.update({f"dropped/{r}": v for r, v in self.by_reason.items()})
            out.update({f"stream_restarts/{k}": v for k, v in self.restarts_by_key.items()})
            out["dropped_malformed"] = sum(self.by_key.values())
        return out


class StreamGuard:
    """Sequence numbers per key and sender: each sender's must increase.

    A sample from a sender not seen on the key before starts a new stream (a restarted publisher
    has a new id); flagged as a restart when the key had another sender. Without a sender id (old
    recordings, replays), a sequence that starts over from below ``restart_window`` is a restart.
    Anything else that does not increase (a duplicate, a replayed or reordered sample) is refused.
    """

    MAX_SENDERS_PER_KEY = 8

    def __init__(self, restart_window: int = 1000):
        self.restart_window = restart_window
        self._last: dict[str, dict[int, int]] = {}

    def admit(self, key: str, attachment: "codec.Attachment | None") -> bool:
        """True if the sample starts a new stream after another; raises :class:`MalformedMessage` if refused."""
        if attachment is None:
            return False  # no sequence to check (a client that sends none)
        senders = self._last.setdefault(key, {})
        last = senders.get(attachment.sender)
        seq = attachment.seq
        if last is None:
            had_other = bool(senders)
            senders[attachment.sender] = seq
            if len(senders) > self.MAX_SENDERS_PER_KEY:
                del senders[next(iter(senders))]  # the oldest sender: long gone
            return had_other
        if seq > last:
            senders[attachment.sender] = seq
            return False
        if attachment.sender == 0 and seq < last and seq < self.restart_window:
            senders[0] = seq
            return True
        raise MalformedMessage(f"sequence {seq} after {last} from the same sender", "duplicate" if seq == last else "out_of_order")


def decode_sample(sample: zenoh.Sample, topic: keys.Topic | None, drops: DropCounter,
                  guard: StreamGuard | None = None) -> Received | None:
    """A sample as a :class:`Received`, or None (counted in ``drops``) when it does not decode,
    breaks its contract, or (with a ``guard``) comes out of its sender's order."""
    key = str(sample.key_expr)
    payload = sample.payload.to_bytes()
    msg_type = topic.msg_type if topic else keys.message_type_for_key(key)
    if msg_type is None:
        drops.add(key, "no message type is registered for this key", "unknown_key")
        return None
    try:
        msg = codec.decode(msg_type, payload)
        attachment = codec.Attachment.from_bytes(sample.attachment.to_bytes() if sample.attachment is not None else None)
        new_stream = guard.admit(key, attachment) if guard is not None else False
    except MalformedMessage as exc:
        drops.add(key, str(exc), exc.reason)
        return None
    if new_stream:
        drops.restarted(key)
    return Received(
        key=key,
        msg=msg,
        seq=attachment.seq if attachment else None,
        send_wall_ns=attachment.send_wall_ns if attachment else None,
        receive_wall_ns=time.time_ns(),
        payload=payload,
        new_stream=new_stream,
        sender=attachment.sender if attachment else None,
    )


class PullSubscriber:
    """Subscribes to one topic's key; samples wait in Zenoh's own channel until pulled.

    No Python runs on Zenoh's threads: the caller's thread pulls and decodes. For 500 Hz streams
    read together, that spares a GIL hand-over and a thread wake-up per sample.
    """

    def __init__(self, session: zenoh.Session, key_expr: str, topic: keys.Topic, drops: DropCounter | None = None,
                 capacity: int = 256):
        self.key_expr = key_expr
        self.topic = topic
        self.drops = drops or DropCounter()
        self.guard = StreamGuard()
        self.received = 0
        # A ring: when the reader falls behind, the oldest samples go (a frame missing one is counted
        # where frames are assembled); a FIFO would block Zenoh's receiving thread, and with it every key.
        self._subscriber = session.declare_subscriber(key_expr, zenoh.handlers.RingChannel(capacity))

    def recv(self) -> Received | None:
        """Block until a sample comes (None if it did not decode). Raises ``zenoh.ZError`` once the
        session is closed: the way out for a thread blocked here."""
        return self._decoded(self._subscriber.recv())

    def try_recv(self) -> Received | None | bool:
        """The next waiting sample, None if it did not decode, False if none is waiting."""
        sample = self._subscriber.try_recv()
        return False if sample is None else self._decoded(sample)

    def _decoded(self, sample: zenoh.Sample) -> Received | None:
        received = decode_sample(sample, self.topic, self.drops, self.guard)
        if received is not None:
            self.received += 1
        return received

    def undeclare(self) -> None:
        self._subscriber.undeclare()


class TypedSubscriber:
    """Subscribes to a key expression of one topic (or any binpick key if ``topic`` is None).

    With ``on_message`` the callback gets each :class:`Received` on Zenoh's thread: it must not
    block or call Zenoh. Without it, messages wait in :attr:`queue` for :meth:`get`.
    """

    def __init__(
        self,
        session: zenoh.Session,
        key_expr: str,
        topic: keys.Topic | None = None,
        on_message: Callable[[Received], None] | None = None,
        drops: DropCounter | None = None,
    ):
        self.key_expr = key_expr
        self.topic = topic
        self.drops = drops or DropCounter()
        self.guard = StreamGuard()
        self.received = 0
        self.queue: queue.SimpleQueue[Received] = queue.SimpleQueue()
        self._on_message = on_message or self.queue.put
        self._subscriber = session.declare_subscriber(key_expr, self._callback)

    def _callback(self, sample: zenoh.Sample) -> None:
        received = decode_sample(sample, self.topic, self.drops, self.guard)
        if received is None:
            return
        self.received += 1
        try:
            self._on_message(received)
        except Exception:  # a user callback's bug must not kill Zenoh's thread silently
            log.exception("subscriber callback for %s failed", received.key)

    def get(self, timeout_s: float | None = None) -> Received | None:
        try:
            return self.queue.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def drain(self) -> list[Received]:
        out = []
        while True:
            try:
                out.append(self.queue.get_nowait())
            except queue.Empty:
                return out

    def undeclare(self) -> None:
        self._subscriber.undeclare()
