"""Reads an MCAP file as a stream of raw messages, finalised or not (knows nothing of Zenoh or protobuf).

A file whose writer was killed has no summary and may end inside a chunk. It is read in stream
mode, chunk by chunk; a chunk that is cut short or fails its CRC ends the read, so every message
returned comes from a complete chunk. :attr:`McapReader.stop_reason` then says where and why.
"""
from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from services.recorder.errors import RecordingError

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary start, summary offset start, crc
_RECORD_SIZE_LIMIT = 1 << 32


@dataclass(frozen=True)
class ChannelInfo:
    """A channel with its schema (schema fields empty for a schemaless channel)."""

    id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]
    schema_name: str = ""
    schema_encoding: str = ""
    schema_data: bytes = b""


@dataclass(frozen=True)
class RawMessage:
    channel: ChannelInfo
    sequence: int
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class ReadState:
    """What a pass over the file found besides the messages."""

    complete: bool = False          # read through to the footer
    stop_reason: str | None = None  # why reading stopped early, with the byte offset
    header: Header | None = None
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)


class McapReader:
    """An MCAP file on disk. :meth:`messages` may be called more than once (each call reads the file again)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise RecordingError(f"{self.path}: no such file")
        if not self.path.is_file():
            raise RecordingError(f"{self.path} is not a file")
        self.size_bytes = self.path.stat().st_size
        with open(self.path, "rb") as f:
            head = f.read(len(MAGIC))
            if head != MAGIC:
                what = "empty" if not head else "not an MCAP file (no MCAP magic at its start)"
                raise RecordingError(f"{self.path}: {what}")
            self.finalised = self._has_footer(f)
        self.state = ReadState()

    def _has_footer(self, f) -> bool:
        """A finalised file ends with a footer record and the magic again."""
        if self.size_bytes < 2 * len(MAGIC) + _FOOTER_RECORD_SIZE:
            return False
        f.seek(self.size_bytes - len(MAGIC) - _FOOTER_RECORD_SIZE)
        tail = f.read(_FOOTER_RECORD_SIZE + len(MAGIC))
        opcode, length = struct.unpack_from("<BQ", tail)
        return tail[-len(MAGIC):] == MAGIC and opcode == Opcode.FOOTER and length == _FOOTER_RECORD_SIZE - 9

    def messages(self) -> Iterator[RawMessage]:
        """Messages in file order; :attr:`state` tells afterwards whether the whole file was read."""
        state = self.state = ReadState()
        schemas: dict[int, Schema] = {}
        with open(self.path, "rb") as f:
            reader = StreamReader(f, emit_chunks=True, record_size_limit=_RECORD_SIZE_LIMIT)
            records = reader.records
            offset = f.tell()  # end of the last record read whole
            while True:
                try:
                    record = next(records)
                    inner = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
                except StopIteration:
                    state.complete = True
                    return
                except Exception as exc:
                    # A cut or damaged chunk fails in whichever decoder meets it first (zstd, lz4, CRC,
                    # struct, or mcap's EndOfFile): all of them mean "no complete record here".
                    if offset >= self.size_bytes:
                        state.stop_reason = f"the file ends at byte {self.size_bytes}, right after a complete record, with no summary"
                    elif isinstance(exc, EndOfFile):
                        state.stop_reason = (f"the file ends inside a record: its last {self.size_bytes - offset} bytes "
                                             f"(from byte {offset}) are an incomplete chunk, left out")
                    else:
                        state.stop_reason = (f"unreadable record at byte {offset} of {self.size_bytes} "
                                             f"({type(exc).__name__}: {exc}); the rest of the file is left out")
                    return
                offset = f.tell()
                for item in inner:
                    if isinstance(item, Message):
                        channel = state.channels.get(item.channel_id)
                        if channel is None:
                            state.stop_reason = f"message on unknown channel {item.channel_id} near byte {offset}"
                            return
                        yield RawMessage(channel, item.sequence, item.log_time, item.publish_time, item.data)
                    elif isinstance(item, Schema):
                        schemas[item.id] = item
                    elif isinstance(item, Channel):
                        schema = schemas.get(item.schema_id)
                        state.channels[item.id] = ChannelInfo(
                            id=item.id, topic=item.topic, message_encoding=item.message_encoding, metadata=dict(item.metadata),
                            schema_name=schema.name if schema else "", schema_encoding=schema.encoding if schema else "",
                            schema_data=schema.data if schema else b"",
                        )
                    elif isinstance(item, Metadata):
                        state.metadata[item.name] = dict(item.metadata)
                    elif isinstance(item, Header):
                        state.header = item
                    elif isinstance(item, (DataEnd, Footer)):
                        pass


__all__ = ["ChannelInfo", "McapReader", "RawMessage", "ReadState"]
