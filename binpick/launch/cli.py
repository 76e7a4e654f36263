"""``binpick launch DEPLOYMENT.json``: start a deployment's services and keep them alive until Ctrl-C.

Progress lines go to stdout and to RUN_DIR/launcher.log; each service's stdout and stderr go to
RUN_DIR/<name>.log. Exit status: 0 after a clean stop, 1 if a critical service failed, 2 for an
unusable deployment file.
"""
from __future__ import annotations

import argparse
import shlex
import signal
import sys
from pathlib import Path

from binpick.errors import ConfigError
from binpick.launch.deployment import load_deployment
from binpick.launch.errors import LaunchError
from binpick.launch.launcher import Launcher, new_run_dir


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick launch", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("deployment", type=Path, help="deployment file, e.g. deploy/cell.json")
    parser.add_argument("--run-dir", type=Path, help="folder for the logs (default: runs/<timestamp>/)")
    parser.add_argument("--router-endpoint", metavar="ENDPOINT",
                        help="move the router (embedded or not) to ENDPOINT; sessions that connected to the old one follow")
    parser.add_argument("--dry-run", action="store_true", help="check the file and print each service's command line, start nothing")
    args = parser.parse_args(argv)
    try:
        deployment = load_deployment(args.deployment)
    except ConfigError as exc:
        print(f"binpick launch: {exc}", file=sys.stderr)
        return 2
    if args.router_endpoint:
        if deployment.security is not None and not args.router_endpoint.startswith("tls/"):
            print(f"binpick launch: {args.deployment} is a secure cell: its router endpoint must be tls/, not {args.router_endpoint!r}",
                  file=sys.stderr)
            return 2
        deployment = deployment.with_router_endpoint(args.router_endpoint)
    run_dir = args.run_dir or new_run_dir()
    if args.dry_run:
        where = "embedded, listening on" if deployment.router.embedded else "external (zenohd), at"
        print(f"cell {deployment.cell}; router {where} {deployment.router.endpoint}")
        router = deployment.router_service()
        for spec in ((router,) if router is not None else ()) + deployment.services:
            command = spec.command(deployment.cell, run_dir, deployment.deploy_dir)
            token = spec.liveliness or "(none)"
            print(f"{spec.name}: liveliness {token}, restart {spec.restart}, startup timeout {spec.startup_timeout_s:g} s")
            print(f"  {shlex.join(command)}")
        return 0
    launcher = Launcher(deployment, run_dir)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: launcher.request_stop())
    try:
        launcher.start()
    except LaunchError as exc:
        launcher.stop()
        print(f"binpick launch: {exc}", file=sys.stderr)
        return 1
    except ConfigError as exc:  # e.g. the router endpoint is taken
        launcher.stop()
        print(f"binpick launch: {exc}", file=sys.stderr)
        return 2
    return launcher.run()
