"""Two hosts on one machine: two network namespaces joined by a veth pair (needs root or
CAP_SYS_ADMIN + CAP_NET_ADMIN). The two-host test and ``binpick bench two-host`` run the cell's
two halves in them; the link between them can be cut and restored like a cable."""
from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass

# the addresses deploy/two_host/*.json name; inside namespaces of their own they collide with nothing
VISION_IP, REALTIME_IP = "192.168.10.1", "192.168.10.2"


class NamespaceError(RuntimeError):
    """The namespaces or their link could not be made (the message names the missing privilege)."""


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


@dataclass
class TwoHosts:
    """``vision`` and ``realtime`` namespaces; ``tag`` keeps concurrent pairs apart."""

    tag: str
    vision_ip: str = VISION_IP
    realtime_ip: str = REALTIME_IP

    @property
    def vision(self) -> str:
        return f"{self.tag}-vision"

    @property
    def realtime(self) -> str:
        return f"{self.tag}-rt"

    @property
    def links(self) -> tuple[str, str]:
        return f"{self.tag}v", f"{self.tag}r"

    def make(self) -> "TwoHosts":
        for ns in (self.vision, self.realtime):
            r = _ip("netns", "add", ns)
            if r.returncode != 0:
                self.remove()
                raise NamespaceError(f"cannot make a network namespace (needs root or CAP_SYS_ADMIN): {r.stderr.strip()}")
        v, rt = self.links
        for step in [
            ("link", "add", v, "type", "veth", "peer", "name", rt),
            ("link", "set", v, "netns", self.vision), ("link", "set", rt, "netns", self.realtime),
            ("-n", self.vision, "addr", "add", f"{self.vision_ip}/24", "dev", v),
            ("-n", self.realtime, "addr", "add", f"{self.realtime_ip}/24", "dev", rt),
            ("-n", self.vision, "link", "set", v, "up"), ("-n", self.realtime, "link", "set", rt, "up"),
            ("-n", self.vision, "link", "set", "lo", "up"), ("-n", self.realtime, "link", "set", "lo", "up"),
        ]:
            r = _ip(*step)
            if r.returncode != 0:
                self.remove()
                raise NamespaceError(f"cannot join the namespaces with a veth pair (needs CAP_NET_ADMIN): "
                                     f"ip {' '.join(step)}: {r.stderr.strip()}")
        return self

    def set_link(self, up: bool) -> None:
        """Cable in or out: both ends of the veth pair up or down."""
        for ns, dev in ((self.vision, self.links[0]), (self.realtime, self.links[1])):
            r = _ip("-n", ns, "link", "set", dev, "up" if up else "down")
            if r.returncode != 0:
                raise NamespaceError(f"ip -n {ns} link set {dev}: {r.stderr.strip()}")

    def argv(self, host: str, argv: list[str]) -> list[str]:
        """``argv`` run on ``host`` ("vision" or "realtime")."""
        return ["ip", "netns", "exec", self.vision if host == "vision" else self.realtime, *argv]

    def remove(self) -> None:
        for ns in (self.vision, self.realtime):
            _ip("netns", "del", ns)  # takes the veth pair with it


def unique_tag(prefix: str = "bp") -> str:
    """Short enough for interface names (15 characters with the one-letter suffix)."""
    return f"{prefix}{os.getpid() % 100000}"
