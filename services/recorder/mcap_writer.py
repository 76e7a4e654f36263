"""A chunked, compressed MCAP writer for raw message bytes (knows nothing of Zenoh or of protobuf).

Chunks close when they exceed ``chunk_size`` bytes or when the caller calls :meth:`flush`; each
closed chunk is pushed to the operating system at once, so a writer killed with SIGKILL leaves a
file that reads (in stream mode) up to its last closed chunk.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer

from services.recorder.errors import RecordingError

PROFILE = "binpick"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
_U64_MAX = (1 << 64) - 1
# ~1.7 depth frames of 640x480; small streams close chunks by flush(). Compressing a chunk holds the
# writer: at 4 MiB that took 108 ms beside a loaded cell (the stall watch reported the recorder
# standing still for 150 ms), at 1 MiB 44 ms, for a compression ratio of 4.63 instead of 4.70; and
# a killed recorder loses less (its file reads up to the last chunk).
DEFAULT_CHUNK_SIZE = 1024 * 1024


@dataclass(frozen=True)
class SchemaSpec:
    """An MCAP schema record: name, encoding (e.g. "protobuf") and the encoding's schema bytes."""

    name: str
    encoding: str
    data: bytes


class McapWriter:
    """Writes messages to ``path``; call :meth:`finish` to write the summary and the index."""

    def __init__(self, path: str | Path, compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_SIZE,
                 library: str = "binpick-recorder", overwrite: bool = False):
        if compression not in COMPRESSIONS:
            raise RecordingError(f"compression must be one of {', '.join(COMPRESSIONS)}, not {compression!r}")
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb" if overwrite else "xb")
        except FileExistsError:
            raise RecordingError(f"{self.path} exists; choose another name or allow overwriting") from None
        except OSError as exc:
            raise RecordingError(f"cannot create {self.path}: {exc.strerror}") from None
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._writer.start(profile=PROFILE, library=library)
        self._file.flush()  # the magic and header reach the disk even if we are killed at once
        self._schemas: dict[str, int] = {}
        self._channel_count = 0
        self.message_count = 0
        self.unflushed_messages = 0
        self.finished = False

    def add_channel(self, topic: str, message_encoding: str, schema: SchemaSpec | None, metadata: dict[str, str] | None = None) -> int:
        """Registers a channel (and its schema, once per schema name); returns the channel id."""
        schema_id = 0
        if schema is not None:
            schema_id = self._schemas.get(schema.name, 0)
            if not schema_id:
                schema_id = self._schemas[schema.name] = self._writer.register_schema(schema.name, schema.encoding, schema.data)
        self._channel_count += 1
        return self._writer.register_channel(topic, message_encoding, schema_id, dict(metadata or {}))

    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int) -> None:
        """Appends one message; ``sequence`` is stored modulo 2**32 (MCAP's field is 32 bits), times
        are held to MCAP's unsigned 64 bits (a stamp outside them would end the writer)."""
        self._writer.add_message(channel_id=channel_id, log_time=min(max(0, int(log_time_ns)), _U64_MAX), data=data,
                                 publish_time=min(max(0, int(publish_time_ns)), _U64_MAX), sequence=int(sequence) & 0xFFFFFFFF)
        self.message_count += 1
        self.unflushed_messages += 1

    def flush(self) -> None:
        """Closes the open chunk and hands everything to the operating system."""
        self._writer.flush()
        self.unflushed_messages = 0

    @property
    def bytes_written(self) -> int:
        return self._file.tell()

    def finish(self, metadata: dict[str, dict[str, str]] | None = None) -> None:
        """Writes ``metadata`` records, the summary (schemas, channels, statistics, chunk index) and the footer."""
        if self.finished:
            return
        self._writer.flush()
        for name, values in (metadata or {}).items():
            self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})
        self._writer.finish()
        self._file.flush()
        self._file.close()
        self.finished = True
        self.unflushed_messages = 0
