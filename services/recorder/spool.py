"""The recorder's overflow: samples the writer has not caught up with, beyond its memory bound,
wait in an unlinked file beside the recording (in arrival order) instead of being dropped."""
from __future__ import annotations

import struct
import tempfile
import threading
from pathlib import Path

_HEAD = struct.Struct("<QIII")  # receive wall ns, key, payload and attachment lengths
_NO_ATTACHMENT = 0xFFFFFFFF

Item = tuple[str, bytes, "bytes | None", int]  # key, payload, attachment, receive wall ns


class Spool:
    """A first-in first-out file of samples, at most ``max_bytes`` long; emptied, it starts over."""

    def __init__(self, folder: Path | str, max_bytes: int):
        self.max_bytes = max_bytes
        self._file = tempfile.TemporaryFile(dir=folder, prefix=".recorder-spool-")
        self._lock = threading.Lock()
        self._write_pos = 0
        self._read_pos = 0
        self.count = 0          # samples waiting
        self.spooled = 0        # samples that went through the spool, in all

    def append(self, key: str, payload: bytes, attachment: bytes | None, receive_wall_ns: int) -> bool:
        """False (nothing written) when the spool is full."""
        k = key.encode()
        a = b"" if attachment is None else attachment
        record = b"".join((_HEAD.pack(receive_wall_ns, len(k), len(payload), _NO_ATTACHMENT if attachment is None else len(a)),
                           k, payload, a))
        with self._lock:
            if self._write_pos + len(record) > self.max_bytes:
                return False
            self._file.seek(self._write_pos)
            self._file.write(record)
            self._write_pos += len(record)
            self.count += 1
            self.spooled += 1
        return True

    def pop(self) -> Item | None:
        """The oldest waiting sample, or None."""
        with self._lock:
            if not self.count:
                return None
            self._file.flush()
            self._file.seek(self._read_pos)
            t_ns, nk, np_, na = _HEAD.unpack(self._file.read(_HEAD.size))
            key = self._file.read(nk).decode()
            payload = self._file.read(np_)
            attachment = None if na == _NO_ATTACHMENT else self._file.read(na)
            self._read_pos = self._file.tell()
            self.count -= 1
            if not self.count:  # caught up: the file starts over
                self._file.seek(0)
                self._file.truncate()
                self._read_pos = self._write_pos = 0
        return key, payload, attachment, t_ns

    @property
    def size_bytes(self) -> int:
        with self._lock:
            return self._write_pos - self._read_pos

    def close(self) -> None:
        self._file.close()
