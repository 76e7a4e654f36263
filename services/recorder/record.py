"""``binpick record [-k KEYEXPR]... -o FILE.mcap``: record keys of the cell to an MCAP file.

Every sample is written as it came off the wire (no re-encoding), with its protobuf schema
embedded, log_time = receive time (wall ns), publish_time = the message's own stamp (sim ns) and
sequence = the publisher's sequence number from the attachment. Chunks close every
--flush-interval seconds (or sooner when large), so a killed recorder loses at most about that
much; SIGINT/SIGTERM finalise the file (summary and index).
"""
from __future__ import annotations

import argparse
import json
import logging
import queue
import sys
import threading
import time
from pathlib import Path

import zenoh

from binpick import keys
from binpick.errors import BinpickError
from binpick.service.frame import ServiceFrame, add_common_args
from services.recorder.mcap_writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE, McapWriter
from services.recorder.sink import SampleSink

log = logging.getLogger("binpick.recorder")

_STOP = object()


class Recorder:
    """Subscribes ``key_exprs`` on ``session`` and writes what arrives through ``sink`` from its own thread.

    The Zenoh callback only copies the sample's bytes into a queue; decoding stamps, compressing
    and writing happen on the writer thread. Call :meth:`close` to stop and finalise the file.
    """

    def __init__(self, session: zenoh.Session, key_exprs: list[str], sink: SampleSink, flush_interval_s: float = 1.0):
        self.sink = sink
        self.flush_interval_s = flush_interval_s
        self.error: BaseException | None = None
        self.failed = threading.Event()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._exprs = [zenoh.KeyExpr(k) for k in key_exprs]
        self._thread = threading.Thread(target=self._run, name="recorder-writer", daemon=True)
        self._thread.start()
        self._subscribers = [session.declare_subscriber(expr, self._callback(i)) for i, expr in enumerate(self._exprs)]
        self._closed = False

    def _callback(self, index: int):
        earlier = self._exprs[:index]
        put = self._queue.put

        def on_sample(sample: zenoh.Sample) -> None:
            # a sample matching an earlier key expression arrives on that subscriber too: keep one copy
            if earlier and any(expr.includes(sample.key_expr) for expr in earlier):
                return
            attachment = sample.attachment
            put((str(sample.key_expr), sample.payload.to_bytes(), attachment.to_bytes() if attachment is not None else None, time.time_ns()))

        return on_sample

    @property
    def backlog(self) -> int:
        return self._queue.qsize()

    def _run(self) -> None:
        try:
            next_flush = time.monotonic() + self.flush_interval_s
            while True:
                try:
                    item = self._queue.get(timeout=max(0.0, next_flush - time.monotonic()))
                except queue.Empty:
                    item = None
                if item is _STOP:
                    return
                if item is not None:
                    self.sink.add(*item)
                now = time.monotonic()
                if now >= next_flush:
                    if self.sink.writer.unflushed_messages:
                        self.sink.flush()
                    self.sink.stats.set_value("queue_backlog", self._queue.qsize())
                    next_flush = now + self.flush_interval_s
        except BaseException as exc:  # a full disk must stop the service, not leave it recording nothing
            self.error = exc
            log.exception("writing %s failed", self.sink.writer.path)
            self.failed.set()

    def close(self, extra_metadata: dict[str, str] | None = None) -> None:
        """Stops receiving, writes what is queued, and finalises the file."""
        if self._closed:
            return
        self._closed = True
        for sub in self._subscribers:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._queue.put(_STOP)
        self._thread.join()
        if self.error is None:
            self.sink.finish(extra_metadata)


def next_free_path(path: Path) -> Path:
    """``path`` if it does not exist, else the first free ``stem.N.suffix`` (N = 1, 2, ...): a restarted
    recorder never overwrites what it recorded before it crashed."""
    if not path.exists():
        return path
    n = 1
    while (candidate := path.with_name(f"{path.stem}.{n}{path.suffix}")).exists():
        n += 1
    return candidate


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick record", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-k", "--key", action="append", metavar="KEYEXPR",
                        help="key expression to record, repeatable (default: every key of the cell, binpick/<cell>/**)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="MCAP file to write")
    parser.add_argument("--force", action="store_true",
                        help="overwrite the output file if it exists (default: record to NAME.1.mcap, NAME.2.mcap, ... instead)")
    parser.add_argument("--compression", choices=sorted(COMPRESSIONS), default="zstd", help="chunk compression (default: %(default)s)")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, help="close a chunk above this many bytes (default: %(default)s)")
    parser.add_argument("--flush-interval", type=float, default=1.0,
                        help="close the open chunk at least this often, s; bounds what a SIGKILL loses (default: %(default)s)")
    parser.add_argument("--drop-malformed", action="store_true",
                        help="count payloads that do not decode as their key's type but leave them out (default: keep them verbatim)")
    parser.add_argument("--name", default="recorder", help="service name for liveliness and stats (default: %(default)s)")
    add_common_args(parser)
    return parser


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    key_exprs = args.key or [keys.all_keys(args.cell)]
    for expr in key_exprs:
        try:
            zenoh.KeyExpr(expr)
        except Exception as exc:
            print(f"binpick record: invalid key expression {expr!r}: {exc}", file=sys.stderr)
            return 2
    if not args.output.parent.is_dir():
        print(f"binpick record: folder {args.output.parent} does not exist", file=sys.stderr)
        return 1
    output = args.output if args.force else next_free_path(args.output)
    try:
        frame = ServiceFrame.from_args(args.name, args, discover=True)
        with frame:
            if output != args.output:
                log.warning("%s exists (a restart after a crash?); recording to %s instead", args.output, output)
            writer = McapWriter(output, compression=args.compression, chunk_size=args.chunk_size, overwrite=args.force)
            sink = SampleSink(writer, frame.stats, keep_malformed=not args.drop_malformed, on_drop=frame.drops.add)
            try:
                recorder = Recorder(frame.session, key_exprs, sink, args.flush_interval)
            except Exception:
                sink.finish()  # an empty but valid file rather than a half-written one
                raise
            log.info("recording %s to %s", ", ".join(key_exprs), output)
            started_ns = time.time_ns()
            while not frame.wait(0.2) and not recorder.failed.is_set():
                frame.last_stamp_ns = recorder.sink.last_stamp_ns
                frame.stats.set_value("queue_backlog", recorder.backlog)
            recorder.close({"key_exprs": json.dumps(key_exprs), "cell": args.cell,
                            "started_wall_ns": str(started_ns), "stopped_wall_ns": str(time.time_ns())})
            if recorder.error is not None:
                print(f"binpick record: writing {output} failed: {recorder.error}", file=sys.stderr)
                return 1
            log.info("finalised %s: %d messages on %d keys, %d malformed, %d skipped (unknown keys), %d bytes",
                     output, sum(sink.recorded.values()), len(sink.recorded), sum(sink.malformed.values()),
                     sum(sink.skipped_unknown.values()), output.stat().st_size)
    except BinpickError as exc:
        print(f"binpick record: {exc}", file=sys.stderr)
        return 1
    return 0
