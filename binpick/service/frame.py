"""What every binpick service process shares: Zenoh session, liveliness, stats, logging, shutdown."""
from __future__ import annotations

import argparse
import os
import logging
import signal
import sys
import threading
import time
from pathlib import Path

import zenoh

from binpick import codec, keys
from binpick.launch.running_cell import find_running_cell
from binpick.service.stats import Stats
from binpick.transport import (
    DropCounter,
    LatestValue,
    PullSubscriber,
    QueryServer,
    TypedPublisher,
    TypedSubscriber,
    ZenohSettings,
    declare_alive,
    open_session,
)
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT, run_bounded

DEFAULT_SECURE_ENDPOINT = "tls/127.0.0.1:7447"  # the cell's router on loopback, with a keystore

log = logging.getLogger(__name__)
# a service asked to stop exits within this even when Zenoh teardown blocks (a clean teardown takes
# milliseconds; supervisors here give a stopped service 2.5-5 s before the next signal)
TEARDOWN_TIMEOUT_S = 2.0


def add_common_args(parser: argparse.ArgumentParser) -> None:
    """Options every service and client command takes."""
    group = parser.add_argument_group("cell and transport")
    group.add_argument("--cell", default=keys.DEFAULT_CELL, help="cell name, the second chunk of every key (default: %(default)s)")
    group.add_argument("--zenoh-config", type=Path, help="Zenoh JSON5 config file (deploy/zenoh/*.json5); the options below override it")
    group.add_argument("--zenoh-mode", choices=("peer", "client", "router"), default=None,
                       help="Zenoh session mode (default: the config file's, else peer)")
    group.add_argument("--connect", action="append", metavar="ENDPOINT",
                       help=f"endpoint to connect to, repeatable (default: the config file's, else {DEFAULT_ROUTER_ENDPOINT})")
    group.add_argument("--listen", action="append", metavar="ENDPOINT",
                       help="endpoint to listen on, repeatable (default: the config file's, else tcp/127.0.0.1:0)")
    group.add_argument("--keystore", type=Path, default=None, metavar="DIR",
                       help="a cell keystore (binpick certs init DIR): connect as a mutual-TLS client of the router with "
                            "--identity's certificate, listening on nothing (default: no TLS, no identity)")
    group.add_argument("--identity", default=None, metavar="NAME",
                       help="the certificate to connect with, from --keystore (sim, controller, vision, recorder, viewer, ...)")
    group.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    group.add_argument("--nice", type=int, default=None, metavar="N",
                       help="scheduling niceness of this service and all its threads; negative numbers win the CPU "
                            "when the machine is busy (real-time services; needs root or CAP_SYS_NICE, else a warning)")
    group.add_argument("--rt-priority", type=int, default=None, metavar="N",
                       help="run this service and all its threads under SCHED_FIFO at priority N (1-99), ahead of every "
                            "ordinary process, as a real-time controller runs (needs root or CAP_SYS_NICE, else a warning)")


# Python hands the GIL to a waiting thread only after this long (default 5 ms): a Zenoh callback
# bringing the next command would wait up to two control cycles behind a busy loop thread.
REALTIME_GIL_SWITCH_S = 0.0002


def tune_for_realtime() -> None:
    """For services with a 2 ms loop: switch threads within 0.2 ms, so callbacks are not starved."""
    sys.setswitchinterval(REALTIME_GIL_SWITCH_S)


_AUTOGROUP_SWITCH = "/proc/sys/kernel/sched_autogroup_enabled"


def apply_niceness(nice: int | None) -> None:
    """Set this process's niceness before any thread starts (Linux: threads inherit it at creation),
    and its autogroup's: with autogroups on, a process's niceness weighs only against others of its
    session, and the launcher starts each service in a session of its own. Without the group's
    niceness, vision at -15 got a fair group's share, no more than a nice-19 job in another shell,
    and waited on the run queue three quarters of the time it had work."""
    if nice is None:
        return
    try:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
        log.info("niceness %d", os.getpriority(os.PRIO_PROCESS, 0))
    except (PermissionError, OSError) as exc:
        log.warning("cannot set niceness %d (%s); running at %d", nice, exc, os.getpriority(os.PRIO_PROCESS, 0))
    _set_autogroup_niceness(nice)


def _set_autogroup_niceness(nice: int) -> None:
    try:
        with open(_AUTOGROUP_SWITCH) as f:
            if f.read().strip() != "1":
                return
        with open("/proc/self/autogroup", "w") as f:
            f.write(str(nice))
    except FileNotFoundError:
        return  # no autogroups in this kernel: the process niceness is all there is
    except OSError as exc:
        log.warning("cannot set the autogroup niceness %d (%s)", nice, exc)
        return
    log.info("autogroup niceness %d", nice)


def apply_realtime_priority(priority: int | None) -> None:
    """SCHED_FIFO at ``priority`` for this process's threads to come (Linux: set on the calling
    thread before any other starts; threads and child processes inherit it). The kernel's RT
    throttling (sched_rt_runtime_us) still leaves ordinary processes 5 % of each CPU."""
    if priority is None:
        return
    if not 1 <= priority <= 99:
        raise SystemExit(f"--rt-priority must be 1..99, got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        log.info("SCHED_FIFO priority %d", os.sched_getparam(0).sched_priority)
    except (AttributeError, PermissionError, OSError) as exc:
        log.warning("cannot run under SCHED_FIFO at priority %d (%s); running as an ordinary process", priority, exc)


def leave_realtime_priority(nice: int | None = None) -> None:
    """Back to the ordinary scheduler, at niceness ``nice`` if given (for a helper process a
    real-time service starts: a camera renderer must not compete with the drive loop)."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, PermissionError, OSError):
        pass
    if nice is not None:
        apply_niceness(nice)


def single_threaded_compute() -> None:
    """One thread for OpenCV's loops and for llvmpipe (Mesa's CPU renderer; set before its GL context
    exists). On 2 cores beside real-time processes that preempt whenever they wake, a loop split
    across two threads waits for its preempted half, and the second thread only takes CPU from the
    services beside it. On a quiet core it costs nothing measurable: a Kinect frame renders in
    6.5-8.8 ms and its noise takes 5.4-5.7 ms either way."""
    os.environ["LP_NUM_THREADS"] = "1"
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:
        pass


def settings_from_args(args: argparse.Namespace, discover: bool = False) -> ZenohSettings:
    """Options given on the command line override the config file; without a file, the defaults apply.
    With ``--keystore`` the session is a TLS client of the router (binpick.security.session).

    ``discover`` (the client tools): with neither ``--connect`` nor ``--zenoh-config`` (nor
    ``--keystore``), connect to the cell that the newest launcher under ``runs/`` runs (``binpick
    demo`` picks a free port when 7447 is taken; a secure cell names its viewer's TLS config), else
    to the default router endpoint."""
    if discover and args.zenoh_config is None and not args.connect and getattr(args, "keystore", None) is None:
        running = find_running_cell()
        if running is not None:
            args.connect = [running.endpoint]
            if running.zenoh_config is not None:
                args.zenoh_config = running.zenoh_config
            if getattr(args, "cell", None) == keys.DEFAULT_CELL:
                args.cell = running.cell
    if getattr(args, "keystore", None) is not None:
        return _secure_settings(args)
    if args.zenoh_config is not None:
        return ZenohSettings(
            mode=args.zenoh_mode,
            connect=tuple(args.connect) if args.connect else None,
            listen=tuple(args.listen) if args.listen else None,
            config_file=args.zenoh_config,
            multicast_scouting=None,
        )
    default = ZenohSettings()
    return ZenohSettings(
        mode=args.zenoh_mode or default.mode,
        connect=tuple(args.connect) if args.connect else default.connect,
        listen=tuple(args.listen) if args.listen else default.listen,
    )


def _secure_settings(args: argparse.Namespace) -> ZenohSettings:
    from binpick.errors import ConfigError
    from binpick.security.session import client_settings, peer_settings

    if args.identity is None:
        raise ConfigError("--keystore needs --identity NAME (whose certificate to connect with)")
    if args.zenoh_mode == "router" or args.zenoh_config is not None:
        raise ConfigError("with --keystore a session is a TLS client of its router, or a peer with a direct link "
                          "(--zenoh-mode peer): no --zenoh-mode router or --zenoh-config")
    connect = tuple(args.connect) if args.connect else (DEFAULT_SECURE_ENDPOINT,)
    if args.zenoh_mode == "peer" or args.listen:
        return peer_settings(args.keystore, args.identity, connect, tuple(args.listen or ()))
    return client_settings(args.keystore, args.identity, connect)


def setup_logging(service: str, level: str = "INFO") -> None:
    logging.basicConfig(
        level=getattr(logging, level),
        stream=sys.stderr,
        format=f"%(asctime)s {service} %(levelname)s %(name)s: %(message)s",
    )


class ServiceFrame:
    """Context manager around one service's session.

    Declares the liveliness token and the stats queryable, turns SIGINT/SIGTERM into :attr:`stop`,
    and on exit undeclares everything and closes the session without hanging.
    """

    def __init__(self, service: str, settings: ZenohSettings | None = None, cell: str = keys.DEFAULT_CELL, handle_signals: bool = True,
                 ready_on_enter: bool = True):
        self.service = service
        self.cell = cell
        self.settings = settings or ZenohSettings()
        self.stats = Stats(service)
        self.drops = DropCounter()
        self.stop = threading.Event()
        self._handle_signals = handle_signals
        self._ready_on_enter = ready_on_enter
        self._token = None
        self._declared: list = []
        self._started = time.monotonic()
        self.last_stamp_ns = 0
        self.session: zenoh.Session | None = None

    @classmethod
    def from_args(cls, service: str, args: argparse.Namespace, ready_on_enter: bool = True,
                  discover: bool = False) -> "ServiceFrame":
        """``ready_on_enter=False``: the service calls :meth:`ready` once its publishers and
        subscribers are declared, so "alive" means ready, not just connected. ``discover``: see
        :func:`settings_from_args` (tools that join a running cell)."""
        setup_logging(service, args.log_level)
        apply_niceness(getattr(args, "nice", None))
        apply_realtime_priority(getattr(args, "rt_priority", None))
        settings = settings_from_args(args, discover=discover)
        return cls(service, settings, cell=args.cell, ready_on_enter=ready_on_enter)

    def __enter__(self) -> "ServiceFrame":
        if self._handle_signals and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, self._on_signal)
        self.session = open_session(self.settings)
        self._declared.append(QueryServer(self.session, keys.stats_key(self.service, self.cell), self._answer_stats))
        log.info("%s connected in cell %s (zenoh %s, connect %s)", self.service, self.cell, self.settings.mode or "from file",
                 list(self.settings.connect or ()))
        if self._ready_on_enter:
            self.ready()
        return self

    def ready(self) -> None:
        """Declare the liveliness token: the service is up and listening."""
        if self._token is None:
            self._token = declare_alive(self.session, self.service, self.cell)
            log.info("%s ready", self.service)

    def _on_signal(self, signum: int, _frame) -> None:
        log.info("%s: %s received, stopping", self.service, signal.Signals(signum).name)
        self.stop.set()

    def _answer_stats(self, _query: zenoh.Query):
        extra = self.drops.counters()
        msg = self.stats.to_msg(self.last_stamp_ns, time.monotonic() - self._started, extra)
        return [(keys.stats_key(self.service, self.cell), codec.encode(msg), None)]

    def publisher(self, topic: keys.Topic) -> TypedPublisher:
        """A publisher for ``topic``; if the topic is a latest-value key, ``get`` answers it too."""
        pub = TypedPublisher(self.session, topic, self.cell)
        self._declared.append(pub)
        if topic.latest:
            self._declared.append(LatestValue(self.session, pub))
        return pub

    def subscriber(self, topic: keys.Topic, on_message=None) -> TypedSubscriber:
        sub = TypedSubscriber(self.session, topic.key(self.cell), topic, on_message=on_message, drops=self.drops)
        self._declared.append(sub)
        return sub

    def pull_subscriber(self, topic: keys.Topic) -> PullSubscriber:
        sub = PullSubscriber(self.session, topic.key(self.cell), topic, drops=self.drops)
        self._declared.append(sub)
        return sub

    def queryable(self, key_expr: str, answer) -> QueryServer:
        server = QueryServer(self.session, key_expr, answer)
        self._declared.append(server)
        return server

    def wait(self, timeout_s: float) -> bool:
        """Sleep up to ``timeout_s`` unless asked to stop; True if stopping."""
        return self.stop.wait(timeout_s)

    def _teardown(self) -> None:
        for item in reversed(self._declared):
            try:
                item.undeclare()
            except Exception:
                pass
        if self._token is not None:
            try:
                self._token.undeclare()
            except Exception:
                pass
        self.session.close()

    def __exit__(self, *exc) -> None:
        self.stop.set()
        # undeclares and the close together within one bound: either can block inside Zenoh
        if not run_bounded(self._teardown, TEARDOWN_TIMEOUT_S, "zenoh-teardown"):
            # the session is not closed, so the query workers cannot leave recv(): no joins
            log.warning("%s: zenoh teardown (undeclare, close) did not finish within %.0f s; exiting anyway", self.service, TEARDOWN_TIMEOUT_S)
        else:
            for item in self._declared:
                if isinstance(item, (QueryServer, LatestValue)):
                    item.join()
        log.info("%s stopped", self.service)
