"""Message codecs: protobuf bytes on the wire, a small attachment beside them.

The attachment carries what Foxglove message types have no field for: the publisher's sequence
number, the wall-clock send time used only to measure transport latency (never for decisions),
and the publisher's id, so a receiver tells a restarted sender (a new id) from a replayed or
reordered sample. Attachments of 16 bytes (recorded before the id existed) read with sender 0.

Every payload is checked against its type's contract (:mod:`binpick.contract`) when decoded.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from google.protobuf.message import DecodeError, Message

from binpick import contract
from binpick.errors import MalformedMessage

_ATTACHMENT_V0 = struct.Struct("<QQ")
_ATTACHMENT = struct.Struct("<QQQ")


@dataclass(frozen=True)
class Attachment:
    seq: int
    send_wall_ns: int
    sender: int = 0  # the publisher's id (64 bits of its Zenoh entity id); 0 = not known

    def to_bytes(self) -> bytes:
        if not self.sender:
            return _ATTACHMENT_V0.pack(self.seq, self.send_wall_ns)
        return _ATTACHMENT.pack(self.seq, self.send_wall_ns, self.sender)

    @classmethod
    def from_bytes(cls, data: bytes | None) -> "Attachment | None":
        if data is None:
            return None
        if len(data) == _ATTACHMENT.size:
            return cls(*_ATTACHMENT.unpack(data))
        if len(data) == _ATTACHMENT_V0.size:
            return cls(*_ATTACHMENT_V0.unpack(data))
        return None


def encode(msg: Message) -> bytes:
    return msg.SerializeToString(deterministic=True)


def decode(msg_type: type[Message], payload: bytes) -> Message:
    """Parse and check a payload; raise :class:`MalformedMessage` saying why it is unusable."""
    msg = msg_type()
    try:
        msg.ParseFromString(payload)
    except (DecodeError, RuntimeError, ValueError) as exc:
        raise MalformedMessage(f"{msg_type.DESCRIPTOR.full_name}: cannot parse {len(payload)} bytes: {exc}", "parse") from exc
    contract.check(msg)
    return msg


def stamp_ns(msg: Message) -> int:
    """Sim-time stamp of any binpick or Foxglove message, ns."""
    fields = msg.DESCRIPTOR.fields_by_name
    if "header" in fields:
        return int(msg.header.stamp_ns)
    if "timestamp" in fields:
        return int(msg.timestamp.seconds) * 1_000_000_000 + int(msg.timestamp.nanos)
    for name in ("transforms", "entities", "deletions"):  # FrameTransforms, SceneUpdate: their first item's stamp
        if name in fields and len(getattr(msg, name)):
            return stamp_ns(getattr(msg, name)[0])
    return 0


def set_stamp_ns(msg: Message, stamp: int) -> None:
    fields = msg.DESCRIPTOR.fields_by_name
    if "header" in fields:
        msg.header.stamp_ns = stamp
    elif "timestamp" in fields:
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(int(stamp), 1_000_000_000)
