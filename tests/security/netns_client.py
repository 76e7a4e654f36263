"""A session for the two-host test, run inside a network namespace (``ip netns exec NS python netns_client.py ...``).

  sub IDENTITY KEYEXPR SECONDS   print {"received": [[key, payload, n], ...]} after SECONDS
  pub IDENTITY KEY N             put N times (payload: the identity), 10 ms apart
  plain ENDPOINT                 try a session without TLS; exit 0 if it was refused
"""
from __future__ import annotations

import json
import sys
import time
from collections import Counter

from binpick.security.session import client_settings
from binpick.transport import close_session, open_session
from binpick.transport.session import ZenohSettings

ENDPOINT = "tls/127.0.0.1:7447"  # this host's router


def main(argv: list[str]) -> int:
    mode = argv[0]
    if mode == "plain":
        try:
            close_session(open_session(ZenohSettings(mode="client", connect=(argv[1],), listen=())))
        except Exception:
            return 0
        return 1
    keystore, identity = argv[1], argv[2]
    session = open_session(client_settings(keystore, identity, (ENDPOINT,), wait_ms=10_000))
    try:
        if mode == "sub":
            seen: Counter = Counter()
            sub = session.declare_subscriber(argv[3], lambda s: seen.update([(str(s.key_expr), s.payload.to_bytes().decode())]))
            print(json.dumps({"ready": True}), flush=True)
            time.sleep(float(argv[4]))
            sub.undeclare()
            print(json.dumps({"received": [[k, p, n] for (k, p), n in sorted(seen.items())]}), flush=True)
        elif mode == "pub":
            for _ in range(int(argv[4])):
                session.put(argv[3], identity.encode())
                time.sleep(0.01)
    finally:
        close_session(session)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
