"""Recorded samples as binpick sees them: key, message type, payload bytes, attachment, stamps.

Reads any file :mod:`services.recorder.record` wrote (finalised or cut short by a kill), in file
(receive) order or in the order replay uses: by the messages' own stamps, ties in file order.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np
from google.protobuf.message import Message

from binpick import codec, keys
from services.recorder import channels
from services.recorder.mcap_reader import ChannelInfo, McapReader, RawMessage
from services.recorder.schema import PROTOBUF, message_class_from_schema

KeyFilter = Callable[[str], bool]


class RecordedSample(NamedTuple):
    """One recorded message. ``attachment.send_wall_ns`` is 0: the recording keeps only the sequence number."""

    key: str
    msg_type: type[Message] | None
    payload: bytes
    attachment: codec.Attachment | None
    publish_time_ns: int  # the message's own (sim) stamp
    log_time_ns: int      # wall-clock receive time at the recorder


def message_type_of(channel: ChannelInfo) -> type[Message] | None:
    """The key's registered type; for keys we do not know, a class built from the embedded schema."""
    msg_type = keys.message_type_for_key(channel.topic)
    if msg_type is None and channel.schema_encoding == PROTOBUF and channel.schema_name:
        msg_type = message_class_from_schema(channel.schema_name, channel.schema_data)
    return msg_type


def _sample(raw: RawMessage, msg_types: dict[int, type[Message] | None]) -> RecordedSample:
    channel = raw.channel
    if channel.id not in msg_types:
        msg_types[channel.id] = message_type_of(channel)
    attachment = codec.Attachment(raw.sequence, 0) if channels.carries_seq(channel.metadata) else None
    return RecordedSample(channel.topic, msg_types[channel.id], raw.data, attachment, raw.publish_time_ns, raw.log_time_ns)


def _selected(reader: McapReader, key_filter: KeyFilter | None, include_malformed: bool) -> Iterator[RawMessage]:
    chosen: dict[int, bool] = {}
    for raw in reader.messages():
        keep = chosen.get(raw.channel.id)
        if keep is None:
            keep = chosen[raw.channel.id] = (key_filter is None or key_filter(raw.channel.topic)) and (
                include_malformed or not channels.is_malformed(raw.channel.metadata))
        if keep:
            yield raw


def iter_samples(path: str | Path | McapReader, key_filter: KeyFilter | None = None,
                 include_malformed: bool = True) -> Iterator[RecordedSample]:
    """Samples in file order (the recorder's receive order)."""
    reader = path if isinstance(path, McapReader) else McapReader(path)
    msg_types: dict[int, type[Message] | None] = {}
    for raw in _selected(reader, key_filter, include_malformed):
        yield _sample(raw, msg_types)


def iter_samples_by_stamp(path: str | Path | McapReader, key_filter: KeyFilter | None = None,
                          include_malformed: bool = True) -> Iterator[RecordedSample]:
    """Samples ordered by publish_time (the messages' own stamps), ties kept in file order.

    Two passes: the first reads only the stamps and works out the order; the second streams the
    file and holds back just the samples that must wait for an earlier-stamped one still to come.
    """
    reader = path if isinstance(path, McapReader) else McapReader(path)
    stamps = np.fromiter((raw.publish_time_ns for raw in _selected(reader, key_filter, include_malformed)), dtype=np.int64)
    order = np.argsort(stamps, kind="stable")  # file index of the k-th sample to emit
    msg_types: dict[int, type[Message] | None] = {}
    pending: dict[int, RecordedSample] = {}
    k = 0
    for index, raw in enumerate(_selected(reader, key_filter, include_malformed)):
        if index >= order.size:
            break  # the file cannot grow between passes, but never index past the first pass
        pending[index] = _sample(raw, msg_types)
        while k < order.size and int(order[k]) in pending:
            yield pending.pop(int(order[k]))
            k += 1
