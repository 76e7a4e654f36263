"""Who the router refused, and where: counted from Zenoh's own access-control and TLS log lines.

Zenoh enforces the rules inside its router but exposes no counter of what it refused. It does
say so in its log: the access-control interceptor writes one trace line per decision
("<zid> on ...CertCommonName(viewer)... is unauthorized to Put (ingress) on binpick/cell0/robot/command"),
and the TLS link a warning per handshake it refused ("peer sent no certificates",
"invalid peer certificate: UnknownIssuer"). :class:`RefusalAudit` reads those lines;
:func:`capture_native_stdout` hands it what Zenoh writes to this process's stdout.
"""
from __future__ import annotations

import logging
import os
import re
import threading
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

log = logging.getLogger("binpick.security.audit")

# Zenoh's log filter for an auditing router: warnings (refused TLS handshakes among them) and every
# access-control decision (trace: allowed ones too; they are dropped unread past a substring test).
AUDIT_LOG_FILTER = "warn,zenoh::net::routing::interceptor::access_control=trace"

_ANSI = re.compile(rb"\x1b\[[0-9;]*m")
_DECISION = re.compile(
    r"(?:Using cached result: )?(?P<zid>[0-9a-f]+)(?: on (?P<subject>\S+))? is unauthorized to "
    r"(?P<what>.+?) \((?P<flow>ingress|egress)\) on (?P<key>\S+)")
_COMMON_NAME = re.compile(r"CertCommonName\(([^)]*)\)")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
# Declaring a key expression makes the router compute (and log) its decision for every message
# kind at once, on the declaring thread: those lines are a cache being filled, not a refusal.
_CACHING = re.compile(r"ACL \((?P<flow>ingress|egress)\): caching permissions for `(?P<key>[^`]*)`")
_TLS_REFUSAL = re.compile(r"zenoh_link_tls::unicast: (?P<why>.+?)(?:\. Hint:.*)?$")


@dataclass
class RefusalAudit:
    """Counts refusals by (common name, message kind, direction, key) and refused TLS handshakes by reason."""

    on_first: Callable[[str], None] | None = None   # called with a line the first time a refusal of a kind is seen
    refusals: Counter = field(default_factory=Counter)
    links_refused: Counter = field(default_factory=Counter)
    _names: dict[str, str] = field(default_factory=dict)   # zid -> common name, from the uncached lines
    _filling: dict[str, tuple[str, str]] = field(default_factory=dict)  # thread -> (flow, key) of a cache being filled
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def feed(self, line: str) -> bool:
        """Account for one log line; True if it was a refusal."""
        thread_m = _THREAD.search(line)
        thread = thread_m.group(1) if thread_m else ""
        caching = _CACHING.search(line) if "caching permissions" in line else None
        if caching is not None:
            self._filling[thread] = (caching.group("flow"), caching.group("key"))
            return False
        filling = self._filling.pop(thread, None)
        if "unauthorized" in line:
            m = _DECISION.search(line)
            if m is None:
                return False
            if filling is not None and "Using cached result" not in line and filling == (m.group("flow"), m.group("key")):
                self._filling[thread] = filling  # still filling that cache: no message was refused
                return False
            cn = None
            if m.group("subject"):
                found = _COMMON_NAME.search(m.group("subject"))
                cn = found.group(1) if found else None
                if cn is not None:
                    self._names[m.group("zid")] = cn
            cn = cn or self._names.get(m.group("zid"), "?")
            kind = m.group("what").replace("Declare/Undeclare ", "Declare ").lower().replace(" ", "_")
            entry = (cn, kind, m.group("flow"), m.group("key"))
            with self._lock:
                self.refusals[entry] += 1
                first = self.refusals[entry] == 1
            if first and self.on_first is not None:
                self.on_first(f"refused {cn}: {kind} ({m.group('flow')}) on {m.group('key')}")
            return True
        if "zenoh_link_tls::unicast" in line and "WARN" in line:
            m = _TLS_REFUSAL.search(line)
            why = m.group("why") if m else line.strip()
            with self._lock:
                self.links_refused[why] += 1
            if self.on_first is not None and self.links_refused[why] == 1:
                self.on_first(f"refused a TLS link: {why}")
            return True
        return False

    def counters(self) -> dict[str, int]:
        """Flat counters for a stats message: ``refused/<cn>/<kind>/<flow>/<key>`` and ``refused_links/<reason>``."""
        with self._lock:
            out = {f"refused/{cn}/{kind}/{flow}/{key}": n for (cn, kind, flow, key), n in self.refusals.items()}
            out.update({f"refused_links/{why}": n for why, n in self.links_refused.items()})
            out["refused"] = sum(self.refusals.values())
            out["refused_links"] = sum(self.links_refused.values())
        return out

    def total(self, flow: str | None = None, key_suffix: str = "") -> int:
        with self._lock:
            return sum(n for (_cn, _kind, f, key), n in self.refusals.items()
                       if (flow is None or f == flow) and key.endswith(key_suffix))


def capture_native_stdout(audit: RefusalAudit, echo: Callable[[str], None]) -> threading.Thread:
    """Route this process's file descriptor 1 (where Zenoh's native logger writes) through ``audit``.

    Call before ``zenoh.init_log_from_env_or``. Lines that are not access-control decisions
    (warnings, errors) and refusals go on to ``echo``; the allowed decisions are dropped."""
    read_fd, write_fd = os.pipe()
    original = os.dup(1)
    os.dup2(write_fd, 1)
    os.close(write_fd)
    out = os.fdopen(original, "w", buffering=1)

    def pump() -> None:
        pending = b""
        while True:
            chunk = os.read(read_fd, 1 << 16)
            if not chunk:
                return
            pending += chunk
            *lines, pending = pending.split(b"\n")
            for raw in lines:
                if b"is authorized" in raw or b"Msg intercepted" in raw:
                    continue  # the allowed traffic: the bulk of the trace lines (inside a cache fill too)
                line = _ANSI.sub(b"", raw).decode(errors="replace")
                audit.feed(line)
                if b"TRACE" not in raw:
                    out.write(line + "\n")  # warnings and errors stay in the router's log

    thread = threading.Thread(target=pump, name="zenoh-log-audit", daemon=True)
    thread.start()
    echo("auditing the router's access-control decisions and TLS handshakes")
    return thread
