"""``binpick router``: a router-mode Zenoh session on loopback that the cell's peers connect to.

With ``--keystore`` it is the cell's secure router: mutual TLS on every link (tls/ endpoints
only), the cell's access control (binpick/security/acl.py, default deny), a liveliness token and
a stats key of its own (``binpick status`` shows what it refused, by identity and key).
"""
from __future__ import annotations

import argparse
import logging
import signal
import threading
import time
from pathlib import Path

import zenoh

from binpick import codec, keys
from binpick.service.frame import apply_niceness, apply_realtime_priority, setup_logging
from binpick.service.stats import Stats
from binpick.transport import QueryServer, close_session, declare_alive, open_session, router_settings
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT, ZenohSettings

log = logging.getLogger("binpick.router")
SECURE_ENDPOINT = "tls/127.0.0.1:7447"
SUMMARY_EVERY_S = 10.0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick router", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help=f"endpoint to listen on, repeatable (default: {DEFAULT_ROUTER_ENDPOINT}; with --keystore {SECURE_ENDPOINT})")
    parser.add_argument("--connect", action="append", metavar="ENDPOINT", default=[],
                        help="another router to link to (the other host's), repeatable; with --keystore a tls/ endpoint")
    parser.add_argument("--zenoh-config", help="a router JSON5 file (deploy/zenoh/router.json5); --listen overrides its endpoints")
    parser.add_argument("--keystore", type=Path, metavar="DIR", help="the cell keystore (binpick certs init DIR): mutual TLS and access control")
    parser.add_argument("--acl-mode", choices=("cell", "replay"), default="cell",
                        help="with --keystore: the rules of a running cell, or of a cell started for binpick replay (default: %(default)s)")
    parser.add_argument("--no-audit", action="store_true",
                        help="with --keystore: do not count refusals (they are counted from Zenoh's trace log, which costs CPU)")
    parser.add_argument("--cell", default=keys.DEFAULT_CELL, help="cell whose alive/ and stats/ keys this router declares (default: %(default)s)")
    parser.add_argument("--name", default="router",
                        help="name of its liveliness token and stats key; each host's router its own (default: %(default)s)")
    parser.add_argument("--rt-priority", type=int, metavar="N",
                        help="SCHED_FIFO priority (1-99): in a real-time cell every command and sensor sample "
                             "crosses the router, so it must not wait behind the services it relays for")
    parser.add_argument("--nice", type=int, metavar="N", help="niceness, of the process and its autogroup (e.g. -20)")
    parser.add_argument("--log-level", default="INFO")
    args = parser.parse_args(argv)
    setup_logging("router", args.log_level)
    apply_niceness(args.nice)
    apply_realtime_priority(args.rt_priority)  # before Zenoh's threads start: they inherit it
    audit = None
    if args.keystore is not None:
        from binpick.security.session import router_settings as secure_router_settings

        settings = secure_router_settings(args.keystore, tuple(args.listen or (SECURE_ENDPOINT,)), tuple(args.connect), args.acl_mode)
        if not args.no_audit:
            audit = _start_audit()
    else:
        settings = router_settings()
        if args.listen or args.connect:
            settings = ZenohSettings(mode="router", connect=tuple(args.connect), listen=tuple(args.listen or (DEFAULT_ROUTER_ENDPOINT,)))
        if args.zenoh_config:
            settings = ZenohSettings(mode="router", connect=tuple(args.connect), listen=settings.listen if args.listen else (),
                                     config_file=args.zenoh_config)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    session = open_session(settings)
    stats = Stats(args.name)
    started = time.monotonic()

    def answer(_query: zenoh.Query):
        extra = audit.counters() if audit is not None else {}
        msg = stats.to_msg(0, time.monotonic() - started, extra)
        return [(keys.stats_key(args.name, args.cell), codec.encode(msg), None)]

    server = QueryServer(session, keys.stats_key(args.name, args.cell), answer)
    token = declare_alive(session, args.name, args.cell)
    log.info("router listening on %s%s%s", list(settings.listen) or "the config file's endpoints",
             f", linking to {list(settings.connect)}" if settings.connect else "",
             f"; mutual TLS and access control from {args.keystore} ({args.acl_mode})" if args.keystore else "")
    last_total = 0
    while not stop.wait(SUMMARY_EVERY_S if audit is not None else None):
        total = audit.total()
        if total != last_total:
            log.warning("refused %d message(s) so far: %s", total,
                        ", ".join(f"{cn} {kind} {key} x{n}" for (cn, kind, _flow, key), n in audit.refusals.most_common(5)))
            last_total = total
    token.undeclare()
    server.undeclare()
    close_session(session)
    return 0


def _start_audit():
    """Count the access-control refusals from Zenoh's trace log (see binpick.security.audit)."""
    import os

    from binpick.security.audit import AUDIT_LOG_FILTER, RefusalAudit, capture_native_stdout

    audit = RefusalAudit(on_first=lambda line: log.warning("%s", line))
    capture_native_stdout(audit, lambda line: log.info("%s", line))
    os.environ["RUST_LOG"] = AUDIT_LOG_FILTER
    zenoh.init_log_from_env_or("warn")
    return audit
