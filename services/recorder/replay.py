"""``binpick replay FILE``: republish a recording on its original keys.

Payloads go out exactly as recorded (no re-encoding) with the recorded sequence number in the
attachment (its send-time field is the replay's own send time: it only ever measures transport
latency). Order: by the messages' own stamps (publish_time, sim time), ties in recorded order.
Pace: the stamps' spacing (--speed scales it) or as fast as possible (--fast).

A replay does not publish into a cell whose services (emulator, controller, vision) are alive:
their commands and the recording's would both drive the cell. ``--into-live`` does it anyway;
``--cell`` renames the keys into another cell instead. Keys nobody subscribed to are named at the end.
"""
from __future__ import annotations

import argparse
import logging
import sys
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from binpick import codec
from binpick.keys import DEFAULT_CELL, ROOT, cell_of_key, cell_prefix, liveliness_pattern, service_of_liveliness_key, topic_for_key
from binpick.errors import BinpickError
from binpick.service.frame import ServiceFrame, add_common_args, settings_from_args, setup_logging
from binpick.transport import TypedPublisher, ZenohSettings, alive_keys, close_session, open_session
from services.recorder.mcap_reader import McapReader
from services.recorder.samples import KeyFilter, iter_samples_by_stamp

log = logging.getLogger("binpick.replay")


@dataclass
class ReplayResult:
    """What a replay published (per key, after any cell rewrite) and what it had to skip."""

    published: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    skipped_unknown: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    wall_s: float = 0.0
    finalised: bool = True
    note: str | None = None  # why the file's end was not reached cleanly (unfinalised recording)
    stopped: bool = False    # interrupted before the end
    unheard: list[str] = field(default_factory=list)  # keys published with no subscriber listening

    @property
    def total(self) -> int:
        return sum(self.published.values())


def key_filter(key_exprs: list[str] | None) -> KeyFilter | None:
    """A predicate true for keys that one of ``key_exprs`` includes; None (everything) when empty."""
    if not key_exprs:
        return None
    exprs = [zenoh.KeyExpr(k) for k in key_exprs]
    return lambda key: any(expr.includes(zenoh.KeyExpr(key)) for expr in exprs)


def rename_cell(key: str, cell: str | None) -> str:
    """``binpick/<old>/rest`` -> ``binpick/<cell>/rest``; other keys unchanged."""
    parts = key.split("/", 2)
    if cell is None or len(parts) < 3 or parts[0] != ROOT:
        return key
    return f"{cell_prefix(cell)}/{parts[2]}"


def wait_for_subscribers(session: zenoh.Session, out_keys: list[str], timeout_s: float) -> bool:
    """Waits until every key has a matching subscriber (or ``timeout_s`` passes)."""
    probes = [session.declare_publisher(k) for k in out_keys]
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if all(p.matching_status.matching for p in probes):
                return True
            time.sleep(0.005)
        return False
    finally:
        for p in probes:
            p.undeclare()


# Services whose inputs a replay would feed alongside their own peers' messages.
LIVE_ACTORS = ("sim", "controller", "vision")


def live_actors(session: zenoh.Session, cell: str | None, timeout_s: float = 2.0) -> list[str]:
    """``cell/name`` of the emulator, controller and vision services alive in ``cell`` (None: any cell)."""
    tokens = alive_keys(session, liveliness_pattern(cell), timeout_s,
                        wanted=lambda key: service_of_liveliness_key(key) in LIVE_ACTORS)
    return sorted({f"{cell_of_key(key)}/{service_of_liveliness_key(key)}" for key in tokens})


def _out_keys(reader: McapReader, filt: KeyFilter | None, cell: str | None) -> list[str]:
    """The keys a replay will publish on, from one pass over the file's channels."""
    seen: set[str] = set()
    for raw in reader.messages():
        seen.add(raw.channel.topic)
    return sorted({rename_cell(k, cell) for k in seen if (filt is None or filt(k)) and topic_for_key(k) is not None})


def replay_file(
    path: str | Path,
    session_or_settings: zenoh.Session | ZenohSettings,
    speed: float | None = None,
    keys: list[str] | None = None,
    cell: str | None = None,
    include_malformed: bool = True,
    wait_for_subscribers_s: float = 0.0,
    stop: threading.Event | None = None,
) -> ReplayResult:
    """Republishes ``path`` on its original keys (or in ``cell``); returns what was published.

    ``speed``: None publishes as fast as possible (in stamp order); a number paces the messages by
    their stamps, ``speed`` times faster than recorded. ``keys``: key expressions to replay
    (default all). ``wait_for_subscribers_s``: first wait up to this long until every key has a
    subscriber (tests: so nothing goes out before the receiver listens).
    """
    if speed is not None and not speed > 0:
        raise ValueError(f"speed must be positive, not {speed}")
    reader = McapReader(path)
    own_session = not isinstance(session_or_settings, zenoh.Session)
    session = open_session(session_or_settings) if own_session else session_or_settings
    result = ReplayResult(finalised=reader.finalised)
    publishers: dict[str, TypedPublisher | None] = {}  # by recorded key; None: no topic
    filt = key_filter(keys)
    heard: dict[str, bool] = {}  # key: a subscriber matched it while the replay published
    try:
        if wait_for_subscribers_s > 0:
            out = _out_keys(reader, filt, cell)
            if not wait_for_subscribers(session, out, wait_for_subscribers_s):
                log.warning("not every key had a subscriber after %.1f s; replaying anyway", wait_for_subscribers_s)
        start_wall = time.monotonic()
        for sample in iter_samples_by_stamp(reader, filt, include_malformed):
            if stop is not None and stop.is_set():
                result.stopped = True
                break
            pub = publishers.get(sample.key, False)
            if pub is False:
                topic = topic_for_key(sample.key)
                pub = publishers[sample.key] = (
                    TypedPublisher(session, topic, key=rename_cell(sample.key, cell)) if topic is not None else None)
                if pub is None:
                    log.warning("skipping %s: no topic is registered for this key", sample.key)
            if pub is None:
                result.skipped_unknown[sample.key] += 1
                continue
            if result.first_stamp_ns is None:
                result.first_stamp_ns = sample.publish_time_ns
            if speed is not None:
                due = start_wall + (sample.publish_time_ns - result.first_stamp_ns) / 1e9 / speed
                delay = due - time.monotonic()
                if delay > 0 and stop is not None and stop.wait(delay):
                    result.stopped = True
                    break
                if delay > 0 and stop is None:
                    time.sleep(delay)
            attachment = codec.Attachment(sample.attachment.seq, time.time_ns()).to_bytes() if sample.attachment else None
            pub.put_raw(sample.payload, attachment)
            if not heard.get(pub.key):
                heard[pub.key] = pub.has_subscribers
            result.published[pub.key] += 1
            result.last_stamp_ns = sample.publish_time_ns
        result.note = reader.state.stop_reason if not reader.state.complete else None
        result.unheard = sorted(key for key, pub in ((p.key, p) for p in publishers.values() if p is not None)
                                if not heard.get(key) and not pub.has_subscribers)
        result.wall_s = time.monotonic() - start_wall
    finally:
        for pub in publishers.values():
            if pub is not None:
                pub.undeclare()
        if own_session:
            close_session(session)
    return result


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick replay", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", type=Path, help="MCAP file written by binpick record")
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--speed", type=float, default=1.0, help="pace relative to the recorded stamps (default: %(default)s)")
    pace.add_argument("--fast", action="store_true", help="publish as fast as possible, in stamp order")
    parser.add_argument("-k", "--key", action="append", metavar="KEYEXPR", help="replay only keys this expression includes, repeatable")
    parser.add_argument("--skip-malformed", action="store_true", help="leave out payloads the recorder marked malformed")
    parser.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                        help="wait up to S seconds for a subscriber on every key before publishing (default: %(default)s)")
    parser.add_argument("--linger", type=float, default=0.5, metavar="S",
                        help="keep the session open S seconds after the last message so it leaves the host (default: %(default)s)")
    parser.add_argument("--into-live", action="store_true",
                        help="publish even though the cell's own services are alive (default: refuse; or replay into another --cell)")
    parser.add_argument("--name", default="replay", help="service name for liveliness and stats (default: %(default)s)")
    add_common_args(parser)
    # --cell (from the common options) renames the cell; without it keys keep their recorded cell
    parser.set_defaults(cell=None)
    return parser


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.speed is not None and not args.speed > 0:
        print(f"binpick replay: --speed must be positive, not {args.speed}", file=sys.stderr)
        return 2
    try:
        reader = McapReader(args.file)  # fail early, before any session opens, on a missing or foreign file
        if args.cell is not None:
            cell_prefix(args.cell)
        if not reader.finalised:
            print(f"binpick replay: note: {args.file} is not finalised (its recorder did not stop cleanly); "
                  "replaying up to its last complete chunk", file=sys.stderr)
        setup_logging(args.name, args.log_level)
        frame = ServiceFrame(args.name, settings_from_args(args, discover=True), cell=args.cell or DEFAULT_CELL)
        with frame:
            live = [] if args.into_live else live_actors(frame.session, args.cell)
            if live:
                print(f"binpick replay: the cell's own services are alive ({', '.join(live)}); replaying would drive "
                      "the cell alongside them. Stop them, replay into another --cell, or pass --into-live", file=sys.stderr)
                return 1
            result = replay_file(args.file, frame.session, speed=None if args.fast else args.speed, keys=args.key,
                                 cell=args.cell, include_malformed=not args.skip_malformed,
                                 wait_for_subscribers_s=args.wait_subscribers, stop=frame.stop)
            if not result.stopped and args.linger > 0:
                frame.wait(args.linger)
    except (BinpickError, ValueError) as exc:
        print(f"binpick replay: {exc}", file=sys.stderr)
        return 1
    span_s = ((result.last_stamp_ns or 0) - (result.first_stamp_ns or 0)) / 1e9
    print(f"replayed {result.total} messages on {len(result.published)} keys, {span_s:.3f} s of sim time in {result.wall_s:.3f} s"
          + (" (interrupted)" if result.stopped else ""))
    for key, n in sorted(result.published.items()):
        print(f"  {key}: {n}")
    for key, n in sorted(result.skipped_unknown.items()):
        print(f"  skipped {key}: {n} (no topic registered)")
    if result.unheard and len(result.unheard) == len(result.published):
        print("note: nobody subscribed to any of these keys: the messages went nowhere "
              "(is a cell or a recorder running? binpick status shows who is alive)")
    elif result.unheard:
        print(f"note: nobody subscribed to {len(result.unheard)} of {len(result.published)} keys: {', '.join(result.unheard)}")
    if result.note:
        print(f"note: {result.note}")
    if result.finalised and result.note:
        print(f"binpick replay: {args.file} is damaged: {result.note}", file=sys.stderr)
        return 1
    return 130 if result.stopped else 0

