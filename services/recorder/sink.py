"""Turns received samples into MCAP messages: one channel per key, schema embedded, payload verbatim.

Runs on the recorder's writer thread, never inside a Zenoh callback. Knows the key table and the
codec (to find each message's own stamp), not Zenoh.
"""
from __future__ import annotations

import json
import logging
from collections import defaultdict
from collections.abc import Callable

from google.protobuf.message import Message

from binpick import codec, contract, keys
from binpick.errors import MalformedMessage
from binpick.service.stats import Stats
from services.recorder import channels
from services.recorder.mcap_writer import McapWriter
from services.recorder.schema import PROTOBUF, protobuf_schema

log = logging.getLogger(__name__)


class SampleSink:
    """Writes samples to ``writer`` and counts them in ``stats`` (recorded, malformed, skipped per key).

    Malformed payloads (not decodable as their key's type) are kept verbatim on a channel marked
    malformed, unless ``keep_malformed`` is False; a generic MCAP reader fails to decode them.
    """

    def __init__(self, writer: McapWriter, stats: Stats | None = None, keep_malformed: bool = True,
                 on_drop: Callable[[str, str], None] | None = None):
        self.writer = writer
        self.keep_malformed = keep_malformed
        self._on_drop = on_drop  # (key, reason) of each dropped malformed payload, e.g. a service's DropCounter.add
        self.stats = stats or Stats("recorder")
        self._channels: dict[tuple[str, bool, bool], int] = {}
        self._next_seq: dict[int, int] = defaultdict(int)
        self._types: dict[str, type[Message] | None] = {}
        self._last_stamp_by_key: dict[str, int] = {}
        self.last_stamp_ns = 0
        self.recorded: dict[str, int] = defaultdict(int)
        self.malformed: dict[str, int] = defaultdict(int)
        self.skipped_unknown: dict[str, int] = defaultdict(int)

    def add(self, key: str, payload: bytes, attachment: bytes | None, receive_wall_ns: int) -> bool:
        """Records one sample; False if it was skipped (no message type for ``key``, or a dropped malformed payload)."""
        if key not in self._types:
            topic = keys.topic_for_key(key)
            self._types[key] = topic.msg_type if topic is not None else None
        msg_type = self._types[key]
        if msg_type is None:
            if self.skipped_unknown[key] == 0:
                log.warning("skipping %s: no message type is registered for this key", key)
            self.skipped_unknown[key] += 1
            self.stats.count("skipped_unknown")
            self.stats.count(f"skipped_unknown/{key}")
            return False
        malformed = False
        try:
            stamp = codec.stamp_ns(codec.decode(msg_type, payload))
        except MalformedMessage as exc:
            malformed = True
            if self.malformed[key] == 0:
                log.warning("%s a malformed payload on %s: %s", "recording" if self.keep_malformed else "dropping", key, exc)
            self.malformed[key] += 1
            self.stats.count("malformed")
            self.stats.count(f"malformed/{key}")
            if not self.keep_malformed:
                if self._on_drop is not None:
                    self._on_drop(key, str(exc))
                return False
            stamp = self._loose_stamp(msg_type, payload, key)
        parsed = codec.Attachment.from_bytes(attachment)
        channel_id = self._channel(key, msg_type, parsed is not None, malformed)
        if parsed is not None:
            seq = parsed.seq
            if parsed.send_wall_ns:
                self.stats.latency(f"transport/{key}").add((receive_wall_ns - parsed.send_wall_ns) / 1e6)
        else:
            seq = self._next_seq[channel_id]
            self._next_seq[channel_id] += 1
        self.writer.write(channel_id, payload, receive_wall_ns, stamp, seq)
        if not malformed:
            self._last_stamp_by_key[key] = stamp
            self.last_stamp_ns = max(self.last_stamp_ns, stamp)
        self.recorded[key] += 1
        self.stats.count("recorded")
        self.stats.count(f"recorded/{key}")
        return True

    def _loose_stamp(self, msg_type: type[Message], payload: bytes, key: str) -> int:
        """A stamp for a payload that failed validation: its own if it parses, else the key's last one."""
        try:
            stamp = codec.stamp_ns(msg_type.FromString(payload))
        except Exception:  # protobuf's parse errors differ between backends
            stamp = 0
        if not 0 < stamp <= contract.MAX_STAMP_NS:  # random bytes parse into any stamp, or none: no clock's
            stamp = 0
        return stamp or self._last_stamp_by_key.get(key, self.last_stamp_ns)

    def _channel(self, key: str, msg_type: type[Message], has_attachment: bool, malformed: bool) -> int:
        ident = (key, has_attachment, malformed)
        channel_id = self._channels.get(ident)
        if channel_id is None:
            channel_id = self._channels[ident] = self.writer.add_channel(
                key, PROTOBUF, protobuf_schema(msg_type), channels.channel_metadata(has_attachment, malformed))
        return channel_id

    def flush(self) -> None:
        self.writer.flush()
        self.stats.set_value("bytes_written", self.writer.bytes_written)

    def finish(self, extra: dict[str, str] | None = None) -> None:
        """Finalises the file, with a metadata record of what was recorded, malformed and skipped."""
        summary = {
            "recorded": json.dumps(dict(self.recorded), sort_keys=True),
            "malformed": json.dumps(dict(self.malformed), sort_keys=True),
            "skipped_unknown": json.dumps(dict(self.skipped_unknown), sort_keys=True),
            **(extra or {}),
        }
        self.writer.finish({channels.RECORDER_METADATA: summary})
