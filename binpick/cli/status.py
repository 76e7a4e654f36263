"""``binpick status``: who is alive in the cell, with each service's stats."""
from __future__ import annotations

import argparse

from binpick import codec, keys
from binpick.msgs.v1 import stats_pb2
from binpick.service.frame import add_common_args, settings_from_args
from binpick.transport import alive_services, close_session, get, open_session


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick status", description=__doc__)
    add_common_args(parser)
    parser.set_defaults(zenoh_mode="client")  # a one-shot tool: client mode answers reliably at once
    parser.add_argument("--timeout", type=float, default=1.0, help="seconds to wait for replies (default: %(default)s)")
    parser.add_argument("--brief", action="store_true", help="names only, no stats")
    args = parser.parse_args(argv)
    session = open_session(settings_from_args(args, discover=True))
    try:
        names = alive_services(session, args.cell, args.timeout)
        if not names:
            print(f"no binpick service is alive in cell {args.cell}")
            return 1
        for name in names:
            print(name)
            if args.brief:
                continue
            for reply in get(session, keys.stats_key(name, args.cell), args.timeout):
                if reply.ok is None:
                    continue
                stats = codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes())
                print(f"  uptime {stats.uptime_s:.1f} s, sim time {stats.header.stamp_ns / 1e9:.3f} s")
                for counter, value in stats.counters.items():
                    print(f"  {counter}: {value}")
                for value_name, value in stats.values.items():
                    print(f"  {value_name}: {value:g}")
                for lat in stats.latencies:
                    print(f"  {lat.name}: n={lat.count} p50={lat.p50_ms:.3f} ms p99={lat.p99_ms:.3f} ms max={lat.max_ms:.3f} ms")
        return 0
    finally:
        close_session(session)
