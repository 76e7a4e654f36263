"""``binpick watch``: judge a running cell from the emulator's ground truth, as ``binpick demo`` does
for the cell it starts: one line per attempt, then the summary table, and ``summary.json``.

For cells started otherwise (``binpick launch deploy/cell.json``, the two-host layout): it joins the
cell as the ``evaluator`` identity (``--keystore``), the one allowed to read ``sim/truth/**`` besides
the recorder, and ends with the run (the controller's run-end event), at a time limit or on Ctrl-C.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from pathlib import Path

from binpick import keys
from binpick.errors import BinpickError
from binpick.security.session import client_settings
from binpick.service.frame import apply_niceness
from binpick.transport import ZenohSettings, alive_services, close_session, open_session
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT, wait_connected
from experiments.demo import DemoWatcher, summary_table, watch, watched_summary


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick watch", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", default=DEFAULT_ROUTER_ENDPOINT, help="the cell's router (default: %(default)s)")
    parser.add_argument("--keystore", type=Path, help="a secure cell's keystore: connect as its evaluator identity")
    parser.add_argument("--cell", default=keys.DEFAULT_CELL, help="(default: %(default)s)")
    parser.add_argument("--max-sim-s", type=float, default=240.0, help="stop after this much sim time (default: %(default)s)")
    parser.add_argument("--max-wall-s", type=float, default=900.0, help="stop after this much wall time (default: %(default)s)")
    parser.add_argument("--out", type=Path, help="write the summary here as JSON (with each attempt's outcome and wall-clock end)")
    parser.add_argument("--nice", type=int, default=None, metavar="N",
                        help="niceness of this process and its session's autogroup: on a busy machine a starved judge "
                             "falls behind the cell, its router drops what it cannot take, and attempts go missing "
                             "(default: unchanged)")
    args = parser.parse_args(argv)
    apply_niceness(args.nice)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        session = open_session(ZenohSettings(connect=(args.connect,)) if args.keystore is None
                               else client_settings(args.keystore, "evaluator", (args.connect,)))
    except BinpickError as exc:
        print(f"binpick watch: {exc}", file=sys.stderr)
        return 1
    if not wait_connected(session, timeout_s=5.0):
        close_session(session)
        print(f"binpick watch: no router answers at {args.connect} (is the cell running? binpick status shows who is alive)",
              file=sys.stderr)
        return 1
    t0 = time.monotonic()
    alive = alive_services(session, args.cell, timeout_s=1.0)
    print(f"binpick watch: cell {args.cell} at {args.connect}; alive: {', '.join(alive) or 'nobody yet'}", flush=True)
    watcher = DemoWatcher(session, args.cell)
    try:
        watch(watcher, stop, args.max_sim_s, args.max_wall_s, t0)
    finally:
        watcher.drain(lambda line: None)
        watcher.close()
        close_session(session)
    summary = {
        **watched_summary(watcher, t0),
        "attempt_outcomes": [a.success for a in watcher.evaluator.attempts],
        "attempt_end_wall_s": watcher.attempt_end_wall_s,
        "vision_reply_wall_s": watcher.vision_wall_s,
    }
    print()
    print(summary_table(summary))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
