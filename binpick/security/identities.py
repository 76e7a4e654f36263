"""Who may be on the cell's network: one X.509 identity per service or tool.

An identity's name is the common name (CN) of its certificate, which the routers' access control
matches (``access_control`` subjects by ``cert_common_names``, see :mod:`binpick.security.acl`).
"""
from __future__ import annotations

# name: what runs with it
IDENTITIES: dict[str, str] = {
    "router": "the cell's router (binpick router, or the launcher's); also the link between two hosts' routers",
    "sim": "the emulator, or the real drives' bridge: sensors, robot and gripper state, ground truth",
    "controller": "the real-time controller: the only one that moves the arm and the gripper",
    "vision": "the vision service: gripper poses on request",
    "recorder": "the recorder: subscribes to everything, puts nothing",
    "viewer": "tools and viewers (binpick status, get, a Foxglove bridge): subscribe and query, put nothing",
    "evaluator": "experiment evaluators (binpick demo's watcher): like the viewer, and may read sim/truth",
    "replay": "binpick replay: puts the recorded keys, into a cell whose router was started for replay",
}

# The services of a cell: they declare a liveliness token and a stats queryable under their own name.
SERVICES: tuple[str, ...] = ("sim", "controller", "vision", "recorder", "replay", "router")


def check_identity(name: str) -> str:
    """``name`` if it is a known identity, else a ValueError that lists them."""
    if name not in IDENTITIES:
        raise ValueError(f"unknown identity {name!r} (known: {', '.join(IDENTITIES)})")
    return name
