"""Helpers for launcher tests: small deployments of probe services on a free loopback port."""
from __future__ import annotations

from binpick.launch import LaunchEvent, Launcher

from conftest import free_port
from support.probes import probe_argv


def deployment(services: list[dict], cell: str, **top) -> dict:
    """A deployment dict whose embedded router listens on a free loopback port."""
    return {"cell": cell, "router": {"endpoint": f"tcp/127.0.0.1:{free_port()}"}, "services": services, **top}


def probe(name: str, *extra: str, **fields) -> dict:
    """A deployment entry running the probe service under ``name`` (its liveliness token too)."""
    return {"name": name, "argv": probe_argv(name, *extra), "zenoh_args": True, "liveliness": name, **fields}


def events(launcher: Launcher, service: str, kind: str | None = None) -> list[LaunchEvent]:
    return [e for e in launcher.events if e.service == service and (kind is None or e.kind == kind)]
