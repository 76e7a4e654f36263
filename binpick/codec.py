"""Message codecs: protobuf bytes on the wire, a small attachment beside them.

The attachment carries what Foxglove message types have no field for: the publisher's sequence
number, and the wall-clock send time used only to measure transport latency (never for decisions).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from google.protobuf.message import DecodeError, Message

from binpick.errors import MalformedMessage

_ATTACHMENT = struct.Struct("<QQ")


@dataclass(frozen=True)
class Attachment:
    seq: int
    send_wall_ns: int

    def to_bytes(self) -> bytes:
        return _ATTACHMENT.pack(self.seq, self.send_wall_ns)

    @classmethod
    def from_bytes(cls, data: bytes | None) -> "Attachment | None":
        if data is None or len(data) != _ATTACHMENT.size:
            return None
        return cls(*_ATTACHMENT.unpack(data))


def encode(msg: Message) -> bytes:
    return msg.SerializeToString(deterministic=True)


def decode(msg_type: type[Message], payload: bytes) -> Message:
    """Parse and check a payload; raise :class:`MalformedMessage` saying why it is unusable."""
    msg = msg_type()
    try:
        msg.ParseFromString(payload)
    except (DecodeError, RuntimeError, ValueError) as exc:
        raise MalformedMessage(f"{msg_type.DESCRIPTOR.full_name}: cannot parse {len(payload)} bytes: {exc}") from exc
    _check(msg)
    return msg


def _check(msg: Message) -> None:
    """Semantic checks protobuf cannot make: a stamp present, image buffers of the stated size."""
    name = msg.DESCRIPTOR.full_name
    fields = msg.DESCRIPTOR.fields_by_name
    if "header" in fields:
        if not msg.HasField("header"):
            raise MalformedMessage(f"{name}: no header")
    elif "timestamp" in fields and not msg.HasField("timestamp"):
        raise MalformedMessage(f"{name}: no timestamp")
    if name == "foxglove.RawImage":
        if msg.width == 0 or msg.height == 0 or not msg.encoding:
            raise MalformedMessage(f"{name}: an image needs a width, a height and an encoding")
        expected = msg.step * msg.height
        if msg.step < msg.width or len(msg.data) != expected:
            raise MalformedMessage(
                f"{name}: data holds {len(msg.data)} bytes, {msg.height} rows of step {msg.step} need {expected}"
            )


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
