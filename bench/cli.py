"""``binpick bench NAME``: run one benchmark script of ``bench/``; each prints its figures and writes them to a file."""
from __future__ import annotations

import importlib
import pkgutil
import sys

import bench


def _available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if m.name not in ("cli",) and not m.name.startswith("_"))


def main(argv: list[str]) -> int:
    names = _available()
    if argv and argv[0].replace("-", "_") in names:
        argv = [argv[0].replace("-", "_"), *argv[1:]]  # two-host and two_host both name bench/two_host.py
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: binpick bench NAME [options]   (binpick bench NAME --help for its options)\n\nbenchmarks: " + ", ".join(names))
        return 0
    if argv[0] not in names:
        print(f"binpick bench: unknown benchmark {argv[0]!r}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"bench.{argv[0]}")
    return int(module.main(argv[1:]) or 0)
