"""``binpick certs``: the cell's keystore (a CA, one key pair and certificate per identity).

  binpick certs init DIR [--router-host ADDR ...]   a new CA and every identity (refuses an existing CA without --force)
  binpick certs issue DIR NAME [--router-host ...]  a new key pair and certificate for one identity (rotation)
  binpick certs show DIR                            every certificate: CN, issuer, expiry, addresses
  binpick certs acl [--mode cell|replay]           the routers' access_control section, as JSON
  binpick certs router-config DIR --listen EP [--connect EP] -o FILE   a whole router config (for zenohd -c FILE)

Private keys (``*.key``) are written mode 0600 and must never be committed; a keystore inside the
repository (deploy/keystore/) is ignored by git.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from binpick.security.acl import MODES, access_control
from binpick.security.certs import DEFAULT_ROUTER_HOSTS, LISTENERS, Keystore, describe, init_keystore, issue
from binpick.security.identities import IDENTITIES


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick certs", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p_init = sub.add_parser("init", help="a new cell CA and one certificate per identity")
    p_init.add_argument("dir", type=Path)
    p_init.add_argument("--cell", default="cell0", help="cell name written into the certificates (default: %(default)s)")
    p_init.add_argument("--router-host", action="append", metavar="ADDR",
                        help=f"an address or name the router is reached at, repeatable (default: {', '.join(DEFAULT_ROUTER_HOSTS)})")
    p_init.add_argument("--force", action="store_true", help="replace an existing CA (every certificate is reissued)")
    p_issue = sub.add_parser("issue", help="a new key pair and certificate for one identity, from the keystore's CA")
    p_issue.add_argument("dir", type=Path)
    p_issue.add_argument("name", choices=list(IDENTITIES))
    p_issue.add_argument("--router-host", action="append", metavar="ADDR", help="for the router: its addresses")
    p_show = sub.add_parser("show", help="list the keystore's certificates")
    p_show.add_argument("dir", type=Path)
    p_acl = sub.add_parser("acl", help="print the routers' access_control section (JSON)")
    p_acl.add_argument("--mode", choices=MODES, default="cell")
    p_conf = sub.add_parser("router-config", help="a router's whole Zenoh config: mutual TLS and the access control (zenohd -c)")
    p_conf.add_argument("dir", type=Path)
    p_conf.add_argument("--listen", action="append", required=True, metavar="ENDPOINT")
    p_conf.add_argument("--connect", action="append", default=[], metavar="ENDPOINT")
    p_conf.add_argument("--mode", choices=MODES, default="cell")
    p_conf.add_argument("-o", "--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.command == "router-config":
        from binpick.security.session import router_config

        config = router_config(args.dir, tuple(args.listen), tuple(args.connect), args.mode)
        args.out.write_text(f"// binpick certs router-config {args.dir}: mutual TLS and the cell's access control\n"
                            + json.dumps(config, indent=2) + "\n")
        print(f"wrote {args.out}")
        return 0
    if args.command == "init":
        store = init_keystore(args.dir, args.cell, tuple(args.router_host or DEFAULT_ROUTER_HOSTS), force=args.force)
        print(f"keystore {store.root}: a CA and {len(IDENTITIES)} identities ({', '.join(IDENTITIES)})")
        print("\n".join(describe(store)))
    elif args.command == "issue":
        store = Keystore(args.dir)
        hosts = tuple(args.router_host or (DEFAULT_ROUTER_HOSTS if args.name in LISTENERS else ()))
        issue(store, args.name, hosts)
        print("\n".join(line for line in describe(store) if line.startswith(f"{args.name}:")))
    elif args.command == "show":
        print("\n".join(describe(Keystore(args.dir))))
    else:
        print(json.dumps(access_control(args.mode), indent=2))
    return 0
