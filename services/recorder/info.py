"""``binpick info FILE``: channels, counts, duration and rates of an MCAP recording.

Rates are messages per second of sim time, (count - 1) / (last stamp - first stamp) per key,
from the messages' own stamps (publish_time). A file whose recorder was killed is read up to its
last complete chunk and reported as not finalised.

Stamps that make no sense are flagged and left out of durations and rates: a stamp past 2^62 ns,
or one more than an hour of sim time away from the stamps most messages carry (the recording's
own clock). Sequence numbers tell messages lost between a publisher and the recorder: a gap in a
sender's sequence; one that goes back is a restarted sender. What the recorder itself had to drop
is in its metadata record.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from binpick import contract
from services.recorder import channels
from services.recorder.errors import RecordingError
from services.recorder.mcap_reader import McapReader


@dataclass
class KeySummary:
    key: str
    schema: str
    count: int = 0
    malformed: int = 0  # of count, payloads the recorder kept although they did not decode
    payload_bytes: int = 0
    first_stamp_ns: int = 0
    last_stamp_ns: int = 0
    stamps_flagged: int = 0  # of count, stamps that make no sense (not in the first/last stamps, nor the rate)
    seq_gaps: int = 0        # gaps in a sender's sequence numbers
    seq_missing: int = 0     # messages those gaps leave out: lost between the publisher and the recorder
    seq_restarts: int = 0    # sequences that started over (a restarted sender)

    @property
    def rate_hz(self) -> float | None:
        """Messages per second of sim time; None with fewer than two messages or no stamp spread."""
        span_ns = self.last_stamp_ns - self.first_stamp_ns
        n = self.count - self.stamps_flagged
        return (n - 1) * 1e9 / span_ns if n > 1 and span_ns > 0 else None


@dataclass
class RecordingInfo:
    path: str
    size_bytes: int
    finalised: bool
    complete: bool            # read through to the footer
    note: str | None          # why reading stopped early
    keys: list[KeySummary] = field(default_factory=list)
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    first_log_ns: int | None = None
    last_log_ns: int | None = None
    recorder: dict[str, str] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(k.count for k in self.keys)

    @property
    def stamps_flagged(self) -> int:
        return sum(k.stamps_flagged for k in self.keys)

    @property
    def messages_missing(self) -> int:
        """Messages lost between publishers and the recorder (sequence gaps)."""
        return sum(k.seq_missing for k in self.keys)

    @property
    def recorder_dropped(self) -> int:
        """Messages the recorder received but could not keep (its metadata record says)."""
        return sum(json.loads(self.recorder.get("dropped", "{}") or "{}").values())

    @property
    def duration_s(self) -> float:
        """Sim time from the first to the last stamp, s."""
        return 0.0 if self.first_stamp_ns is None else (self.last_stamp_ns - self.first_stamp_ns) / 1e9

    @property
    def wall_duration_s(self) -> float:
        """Receive (wall) time from the first to the last message, s."""
        return 0.0 if self.first_log_ns is None else (self.last_log_ns - self.first_log_ns) / 1e9

    def to_dict(self) -> dict:
        out = asdict(self)
        out.update(message_count=self.message_count, duration_s=self.duration_s, wall_duration_s=self.wall_duration_s,
                   stamps_flagged=self.stamps_flagged, messages_missing=self.messages_missing,
                   recorder_dropped=self.recorder_dropped)
        for entry, summary in zip(out["keys"], self.keys):
            entry["rate_hz"] = summary.rate_hz
        return out


# stamps further than this from the recording's own clock are no stamps of it
STAMP_CLUSTER_GAP_NS = 3600 * 1_000_000_000
_SEQ_MOD = 1 << 32  # MCAP keeps 32 bits of the sequence number


def sensible_stamp_range(stamps: np.ndarray) -> tuple[int, int] | None:
    """The range of the stamps most messages carry: sorted, split where two neighbours lie more than
    an hour apart, the largest group; stamps past 2^62 ns are in none. None if no stamp is sensible."""
    s = np.sort(stamps[stamps <= contract.MAX_STAMP_NS].astype(np.int64))
    if s.size == 0:
        return None
    cuts = np.flatnonzero(np.diff(s) > STAMP_CLUSTER_GAP_NS) + 1
    bounds = np.concatenate(([0], cuts, [s.size]))
    k = int(np.argmax(np.diff(bounds)))
    return int(s[bounds[k]]), int(s[bounds[k + 1] - 1])


class _SeqTracker:
    """Gaps and restarts in one key's sequence numbers (mod 2^32), in file (receive) order."""

    def __init__(self, summary: KeySummary):
        self.summary = summary
        self.last: int | None = None

    def add(self, seq: int) -> None:
        if self.last is not None:
            delta = (seq - self.last) % _SEQ_MOD
            if delta == 0 or delta >= _SEQ_MOD // 2:
                self.summary.seq_restarts += 1  # went back (or repeated): the sender started over
            elif delta > 1:
                self.summary.seq_gaps += 1
                self.summary.seq_missing += delta - 1
        self.last = seq


def inspect_recording(path: str | Path) -> RecordingInfo:
    """Reads every message of ``path`` once and summarises it per key."""
    reader = McapReader(path)
    by_key: dict[str, KeySummary] = {}
    seqs: dict[str, _SeqTracker] = {}
    stamps: dict[str, list[int]] = {}
    first_log = last_log = None
    for raw in reader.messages():
        key = raw.channel.topic
        summary = by_key.get(key)
        if summary is None:
            summary = by_key[key] = KeySummary(key, raw.channel.schema_name or "(no schema)")
            stamps[key] = []
        summary.count += 1
        summary.payload_bytes += len(raw.data)
        if channels.is_malformed(raw.channel.metadata):
            summary.malformed += 1
        if channels.carries_seq(raw.channel.metadata):
            tracker = seqs.get(key)
            if tracker is None:
                tracker = seqs[key] = _SeqTracker(summary)
            tracker.add(raw.sequence)
        stamps[key].append(raw.publish_time_ns)
        log_time = raw.log_time_ns
        first_log = log_time if first_log is None else min(first_log, log_time)
        last_log = log_time if last_log is None else max(last_log, log_time)
    arrays = {key: np.array(v, dtype=np.uint64) for key, v in stamps.items()}
    sensible = sensible_stamp_range(np.concatenate(list(arrays.values()))) if arrays else None
    first_stamp = last_stamp = None
    for key, values in arrays.items():
        summary = by_key[key]
        ok = values[(values >= sensible[0]) & (values <= sensible[1])] if sensible is not None else values[:0]
        summary.stamps_flagged = int(values.size - ok.size)
        if ok.size:
            summary.first_stamp_ns, summary.last_stamp_ns = int(ok.min()), int(ok.max())
            first_stamp = summary.first_stamp_ns if first_stamp is None else min(first_stamp, summary.first_stamp_ns)
            last_stamp = summary.last_stamp_ns if last_stamp is None else max(last_stamp, summary.last_stamp_ns)
    state = reader.state
    return RecordingInfo(
        path=str(path), size_bytes=reader.size_bytes, finalised=reader.finalised, complete=state.complete,
        note=state.stop_reason, keys=sorted(by_key.values(), key=lambda s: s.key),
        first_stamp_ns=first_stamp, last_stamp_ns=last_stamp, first_log_ns=first_log, last_log_ns=last_log,
        recorder=state.metadata.get(channels.RECORDER_METADATA, {}),
    )


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def format_info(info: RecordingInfo) -> str:
    state = "finalised" if info.finalised and info.complete else "NOT finalised"
    lines = [f"file:     {info.path} ({_size(info.size_bytes)}, {state})"]
    if info.note:
        lines.append(f"note:     {info.note}" + ("; read up to the last complete chunk" if not info.finalised else ""))
    lines.append(f"duration: {info.duration_s:.3f} s of sim time (stamps {(info.first_stamp_ns or 0) / 1e9:.3f} .. "
                 f"{(info.last_stamp_ns or 0) / 1e9:.3f} s), recorded over {info.wall_duration_s:.3f} s of wall time")
    lines.append(f"messages: {info.message_count} on {len(info.keys)} keys")
    if info.keys:
        kw = max(len("key"), *(len(k.key) for k in info.keys))
        sw = max(len("schema"), *(len(k.schema) for k in info.keys))
        lines.append(f"  {'key':<{kw}}  {'schema':<{sw}}  {'count':>8}  {'rate Hz':>10}  {'payload':>10}")
        for k in info.keys:
            rate = f"{k.rate_hz:.3f}" if k.rate_hz is not None else "-"
            extra = f"  ({k.malformed} malformed, kept verbatim)" if k.malformed else ""
            lines.append(f"  {k.key:<{kw}}  {k.schema:<{sw}}  {k.count:>8}  {rate:>10}  {_size(k.payload_bytes):>10}{extra}")
    if info.stamps_flagged:
        lines.append(f"stamps:   {info.stamps_flagged} messages carry stamps that make no sense (past 2^62 ns, or over an "
                     "hour from the recording's clock); flagged, not in the duration: "
                     + ", ".join(f"{k.key}: {k.stamps_flagged}" for k in info.keys if k.stamps_flagged))
    gaps = [k for k in info.keys if k.seq_gaps]
    lines.append(f"lost:     {info.messages_missing} messages missing in {sum(k.seq_gaps for k in gaps)} sequence gaps"
                 + (": " + ", ".join(f"{k.key}: {k.seq_missing} in {k.seq_gaps}" for k in gaps) if gaps else "")
                 + f"; {info.recorder_dropped} dropped by the recorder")
    restarts = [k for k in info.keys if k.seq_restarts]
    if restarts:
        lines.append("restarted senders (a sequence that started over): " + ", ".join(f"{k.key}: {k.seq_restarts}" for k in restarts))
    skipped = json.loads(info.recorder.get("skipped_unknown", "{}") or "{}")
    if skipped:
        lines.append("skipped by the recorder (no message type registered): "
                     + ", ".join(f"{key}: {n}" for key, n in sorted(skipped.items())))
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick info", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", type=Path, help="MCAP file")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    args = parser.parse_args(argv)
    try:
        info = inspect_recording(args.file)
    except RecordingError as exc:
        print(f"binpick info: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(info.to_dict(), indent=2) if args.json else format_info(info))
    if info.finalised and not info.complete:
        # a finalised file that cannot be read to its end is damaged, not merely cut short
        print(f"binpick info: {args.file} is damaged: {info.note}", file=sys.stderr)
        return 1
    if not info.finalised:
        print(f"binpick info: note: {args.file} is not finalised (its recorder did not stop cleanly); "
              "the figures cover what was read up to its last complete chunk", file=sys.stderr)
    return 0
