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
from services.recorder.spool import Spool

log = logging.getLogger("binpick.recorder")

_STOP = object()


class Recorder:
    """Subscribes ``key_exprs`` on ``session`` and writes what arrives through ``sink`` from its own thread.

    The Zenoh callback only copies the sample's bytes into a queue; decoding stamps, compressing
    and writing happen on the writer thread. Call :meth:`close` to stop and finalise the file.
    The queue holds at most ``max_backlog_bytes`` of payload in memory; beyond that samples wait
    in an on-disk spool (:class:`Spool`, up to ``max_spool_bytes``) until the writer catches up,
    and only beyond both is a sample dropped, counted per key (on the stats key and in the file's
    metadata). Nothing waits for the writer, so the recorder never slows a publisher.
    """

    def __init__(self, session: zenoh.Session, key_exprs: list[str], sink: SampleSink, flush_interval_s: float = 1.0,
                 max_backlog_bytes: int = 256 * 1024 * 1024, max_spool_bytes: int = 4 * 1024**3):
        self.sink = sink
        self.flush_interval_s = flush_interval_s
        self.max_backlog_bytes = max_backlog_bytes
        self.error: BaseException | None = None
        self.failed = threading.Event()
        self.dropped: dict[str, int] = {}
        self._backlog_lock = threading.Lock()
        self._backlog_bytes = 0
        self._drain_deadline: float | None = None  # set by close(): what is still queued after it is counted, not written
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._spool = Spool(sink.writer.path.parent, max_spool_bytes) if max_spool_bytes > 0 else None
        self._spooling = False  # once samples go to the spool, all do until it is empty (arrival order)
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
            payload = sample.payload.to_bytes()
            attachment = sample.attachment
            item = (str(sample.key_expr), payload, attachment.to_bytes() if attachment is not None else None, time.time_ns())
            with self._backlog_lock:
                spool = self._spooling or self._backlog_bytes + len(payload) > self.max_backlog_bytes
                if spool:
                    self._spooling = True
                else:
                    self._backlog_bytes += len(payload)
            if not spool:
                put(item)
            elif self._spool is None or not self._spool.append(*item):
                with self._backlog_lock:
                    self.dropped[item[0]] = self.dropped.get(item[0], 0) + 1

        return on_sample

    @property
    def backlog(self) -> int:
        """Samples waiting to be written, in memory and in the spool."""
        return self._queue.qsize() + (self._spool.count if self._spool is not None else 0)

    @property
    def spooled(self) -> int:
        """Samples that waited in the spool, in all."""
        return self._spool.spooled if self._spool is not None else 0

    @property
    def backlog_bytes(self) -> int:
        with self._backlog_lock:
            return self._backlog_bytes

    @property
    def dropped_total(self) -> int:
        with self._backlog_lock:
            return sum(self.dropped.values())

    def _run(self) -> None:
        try:
            next_flush = time.monotonic() + self.flush_interval_s
            stopping = False
            while True:
                from_memory = True
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    # memory is empty: the spool's samples came after it, so they are next
                    item = self._spool.pop() if self._spool is not None else None
                    from_memory = False
                    if item is None:
                        with self._backlog_lock:
                            if self._spool is None or not self._spool.count:
                                self._spooling = False
                        if stopping:
                            return
                        try:
                            item = self._queue.get(timeout=max(0.0, next_flush - time.monotonic()))
                            from_memory = True
                        except queue.Empty:
                            item = None
                if item is _STOP:
                    stopping = True  # no sample comes any more: write what is in memory and in the spool
                    continue
                if item is not None:
                    with self._backlog_lock:
                        if from_memory:
                            self._backlog_bytes -= len(item[1])
                        late = self._drain_deadline is not None and time.monotonic() > self._drain_deadline
                        if late:
                            self.dropped[item[0]] = self.dropped.get(item[0], 0) + 1
                    if not late:
                        self.sink.add(*item)
                now = time.monotonic()
                if now >= next_flush:
                    if self.sink.writer.unflushed_messages:
                        self.sink.flush()
                    self.sink.stats.set_value("queue_backlog", self.backlog)
                    next_flush = now + self.flush_interval_s
        except BaseException as exc:  # a full disk must stop the service, not leave it recording nothing
            self.error = exc
            log.exception("writing %s failed", self.sink.writer.path)
            self.failed.set()

    def close(self, extra_metadata: dict[str, str] | None = None, drain_s: float | None = None) -> None:
        """Stops receiving, writes what is queued (for at most ``drain_s``; the rest is counted as
        dropped, so a stop under load still finalises the file within a supervisor's grace period),
        and finalises the file."""
        if self._closed:
            return
        self._closed = True
        if drain_s is not None:
            with self._backlog_lock:
                self._drain_deadline = time.monotonic() + drain_s
        for sub in self._subscribers:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._queue.put(_STOP)
        self._thread.join()
        if self._spool is not None:
            self._spool.close()
        if self.error is None:
            with self._backlog_lock:
                dropped = json.dumps(dict(self.dropped), sort_keys=True)
            self.sink.finish({"dropped": dropped, **(extra_metadata or {})})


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
    parser.add_argument("--max-backlog-mb", type=float, default=256.0,
                        help="payload bytes waiting to be written, at most; beyond it samples are dropped and counted (default: %(default)s)")
    parser.add_argument("--max-spool-gb", type=float, default=4.0,
                        help="beyond the memory backlog, samples wait in a spool file beside the output, up to this size; "
                             "0: none, drop beyond memory (default: %(default)s)")
    parser.add_argument("--stop-drain", type=float, default=2.0, metavar="S",
                        help="on stop, write what is queued for at most this long, count the rest as dropped, and finalise "
                             "(the launcher's SIGINT grace is 5 s; default: %(default)s)")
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
                recorder = Recorder(frame.session, key_exprs, sink, args.flush_interval, int(args.max_backlog_mb * 1024 * 1024),
                                    int(args.max_spool_gb * 1024**3))
            except Exception:
                sink.finish()  # an empty but valid file rather than a half-written one
                raise
            log.info("recording %s to %s", ", ".join(key_exprs), output)
            started_ns = time.time_ns()
            while not frame.wait(0.2) and not recorder.failed.is_set():
                frame.last_stamp_ns = recorder.sink.last_stamp_ns
                frame.stats.set_value("queue_backlog", recorder.backlog)
                frame.stats.set_value("queue_backlog_bytes", recorder.backlog_bytes)
                frame.stats.set_value("dropped_backlog", recorder.dropped_total)
                frame.stats.set_value("spooled", recorder.spooled)
            recorder.close({"key_exprs": json.dumps(key_exprs), "cell": args.cell,
                            "started_wall_ns": str(started_ns), "stopped_wall_ns": str(time.time_ns())}, drain_s=args.stop_drain)
            if recorder.error is not None:
                print(f"binpick record: writing {output} failed: {recorder.error}", file=sys.stderr)
                return 1
            log.info("finalised %s: %d messages on %d keys, %d malformed, %d skipped (unknown keys), %d dropped, %d bytes",
                     output, sum(sink.recorded.values()), len(sink.recorded), sum(sink.malformed.values()),
                     sum(sink.skipped_unknown.values()), recorder.dropped_total, output.stat().st_size)
    except BinpickError as exc:
        print(f"binpick record: {exc}", file=sys.stderr)
        return 1
    return 0
