"""``binpick``: one command, many subcommands; each lives in the module that owns the job.

A subcommand's module exposes ``main(argv: list[str]) -> int`` with its own argparse, so
``binpick SUBCOMMAND --help`` is that module's help.
"""
from __future__ import annotations

import importlib
import os
import sys

from binpick.errors import BinpickError

# Rendering (the emulator's Kinect, in-process experiments) runs on the CPU through Mesa's EGL.
os.environ.setdefault("MUJOCO_GL", "egl")

# name: (module, one-line help). Modules are imported only when their command runs.
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("experiments.demo", "the main job: run the whole cell on loopback and clear a pile"),
    "watch": ("experiments.watch", "judge a running cell's attempts from the emulator's truth, as the demo does"),
    "router": ("binpick.cli.router", "run a Zenoh router-mode session for the cell's peers"),
    "certs": ("binpick.security.cli", "make the cell's keystore: a CA and one certificate per service (mutual TLS)"),
    "launch": ("binpick.launch.cli", "start the services of a deployment file and keep them alive"),
    "status": ("binpick.cli.status", "list the services alive in a cell and their stats"),
    "get": ("binpick.cli.get", "query a key expression and print the decoded replies"),
    "record": ("services.recorder.record", "record keys to an MCAP file"),
    "replay": ("services.recorder.replay", "republish an MCAP recording on its original keys"),
    "info": ("services.recorder.info", "print channels, counts, duration and rates of an MCAP file"),
    "rejects": ("binpick.viz.rejects", "why vision gave no pose: its reasons tallied over a recording, one frame drawn"),
    "foxglove": ("services.foxglove_bridge.bridge", "serve the live cell to Foxglove over its WebSocket protocol (read-only)"),
    "sim": ("sim.service", "run the MuJoCo hardware emulator service"),
    "vision": ("services.vision.service", "run the vision service (gripper poses, Algorithm 1)"),
    "controller": ("services.estimation.service", "run the real-time controller (2 ms loop, motion, estimation)"),
    "bench": ("bench.cli", "run a benchmark: transport, vision, sim, ..."),
    "experiment": ("experiments.cli", "run an experiment of the paper's Section IV against the emulator"),
    "report": ("experiments.report.cli", "measure the README's figures into docs/report.json and regenerate its table"),
}


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: binpick COMMAND [options]   (binpick COMMAND --help for a command's options)", "", "commands:"]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"binpick: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module_name = COMMANDS[name][0]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            print(f"binpick: command {name!r} is not available in this build ({module_name} is missing)", file=sys.stderr)
            return 2
        raise
    try:
        return int(module.main(rest) or 0)
    except BinpickError as exc:  # a configuration or connection problem: the message says it all, no traceback
        print(f"binpick {name}: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # output piped into a reader that stopped early (``| head``): end quietly, as Unix tools do;
        # stdout goes to /dev/null so that flushing it at exit does not raise again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
