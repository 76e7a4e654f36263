"""``binpick get KEYEXPR``: query a key expression and print each reply decoded.

Example: ``binpick get 'binpick/cell0/**/$*pose'`` prints the current poses, each with its stamp
(sim time), and names the pose keys the expression covers that have no value yet. Without
``--connect`` it joins the cell of the newest ``binpick demo`` or ``binpick launch`` (runs/latest).
"""
from __future__ import annotations

import argparse
import json

import zenoh

from google.protobuf import json_format

from binpick import codec, keys
from binpick.errors import MalformedMessage
from binpick.service.frame import add_common_args, settings_from_args
from binpick.transport import close_session, get, open_session


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick get", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("keyexpr", help="Zenoh key expression or selector, e.g. 'binpick/cell0/**/$*pose'")
    add_common_args(parser)
    parser.set_defaults(zenoh_mode="client")  # a one-shot tool: client mode answers reliably at once
    parser.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for replies (default: %(default)s)")
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of text")
    args = parser.parse_args(argv)
    session = open_session(settings_from_args(args, discover=True))
    n = 0
    answered: set[str] = set()
    try:
        for reply in get(session, args.keyexpr, args.timeout):
            if reply.ok is None:
                print(f"error reply: {reply.err.payload.to_bytes().decode(errors='replace')}")
                continue
            key = str(reply.ok.key_expr)
            msg_type = keys.message_type_for_key(key)
            n += 1
            answered.add(key)
            if msg_type is None:
                print(f"{key}: {len(reply.ok.payload.to_bytes())} bytes of an unknown type")
                continue
            try:
                msg = codec.decode(msg_type, reply.ok.payload.to_bytes())
            except MalformedMessage as exc:
                print(f"{key}: malformed: {exc}")
                continue
            body = json_format.MessageToDict(msg, preserving_proto_field_name=True)
            stamp = codec.stamp_ns(msg)
            if args.json:
                print(json.dumps({"key": key, "type": msg.DESCRIPTOR.full_name, "stamp_ns": stamp, "msg": body}), flush=True)
            else:
                print(f"{key} ({msg.DESCRIPTOR.full_name}, stamp {stamp / 1e9:.3f} s sim time):\n  "
                      + json.dumps(body, indent=2).replace("\n", "\n  "), flush=True)
    finally:
        close_session(session)
    silent = unanswered_latest_keys(args.keyexpr, args.cell, answered)
    if silent and not args.json:
        print("no value yet: " + ", ".join(silent))
    if n == 0:
        print(f"no reply for {args.keyexpr}")
        return 1
    return 0


def unanswered_latest_keys(keyexpr: str, cell: str, answered: set[str]) -> list[str]:
    """The latest-value keys of ``cell`` that ``keyexpr`` covers but did not answer (no value yet)."""
    try:
        expr = zenoh.KeyExpr(keyexpr.split("?", 1)[0])
    except Exception:
        return []
    out = []
    for topic in keys.TOPICS:
        key = topic.key(cell)
        if topic.latest and key not in answered and expr.intersects(zenoh.KeyExpr(key)):
            out.append(key)
    return out
