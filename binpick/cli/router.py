"""``binpick router``: a router-mode Zenoh session on loopback that the cell's peers connect to."""
from __future__ import annotations

import argparse
import logging
import signal
import threading

from binpick.service.frame import setup_logging
from binpick.transport import close_session, open_session, router_settings
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT, ZenohSettings

log = logging.getLogger("binpick.router")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick router", description=__doc__)
    parser.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help=f"endpoint to listen on, repeatable (default: {DEFAULT_ROUTER_ENDPOINT})")
    parser.add_argument("--zenoh-config", help="a router JSON5 file (deploy/zenoh/router.json5); --listen overrides its endpoints")
    parser.add_argument("--log-level", default="INFO")
    args = parser.parse_args(argv)
    setup_logging("router", args.log_level)
    settings = router_settings()
    if args.listen:
        settings = ZenohSettings(mode="router", connect=(), listen=tuple(args.listen))
    if args.zenoh_config:
        settings = ZenohSettings(mode="router", connect=(), listen=settings.listen if args.listen else (), config_file=args.zenoh_config)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    session = open_session(settings)
    log.info("router listening on %s", list(settings.listen) or "the config file's endpoints")
    stop.wait()
    close_session(session)
    return 0
