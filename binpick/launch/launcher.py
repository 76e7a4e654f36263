"""The launcher: brings a deployment up, keeps it alive, and takes it down.

It opens the cell's router-mode session itself (embedded default; or joins an existing zenohd),
starts each service in order and waits for its liveliness token, restarts crashed services with
exponential backoff (giving up after too many restarts within a window), writes each service's
stdout and stderr to ``<run_dir>/<name>.log`` and its own progress lines to ``launcher.log``, and
stops everything with SIGINT, then SIGTERM, then SIGKILL. It watches progress as well as
liveliness (:mod:`binpick.launch.progress`): a service alive but stalled is reported after 100 ms
and restarted after 2 s.

Nothing here runs inside a Zenoh callback except putting liveliness changes on a queue.
"""
from __future__ import annotations

import json
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import datetime
from enum import Enum
from pathlib import Path

from binpick.launch.deployment import Deployment, ServiceSpec
from binpick.launch.errors import LaunchError
from binpick.launch.process import ManagedProcess, describe_exit
from binpick.launch.progress import ProgressProbe, StallWatch, main_thread_cpu_s, run_queue_wait_s
from binpick.launch.running_cell import announce, runs_root, withdraw
from binpick.transport import AliveWatcher, ZenohSettings, close_session, open_session


class State(Enum):
    PENDING = "pending"      # not started yet
    STARTING = "starting"    # spawned, waiting for its liveliness token
    ALIVE = "alive"          # token seen (or a plain process that is running)
    BACKOFF = "backoff"      # crashed, waiting to be restarted
    EXITED = "exited"        # finished and not restarted
    FAILED = "failed"        # gave up restarting it
    STOPPED = "stopped"      # stopped by the launcher


@dataclass(frozen=True)
class LaunchEvent:
    """One progress line, kept for callers and tests: what happened to which service, and when."""

    t_s: float               # seconds since the launcher started (monotonic clock)
    service: str
    kind: str                # started, alive, token_lost, not_alive, stalled, resumed, stall_restart, crashed, exited, restart_scheduled, gave_up, signal, stopped
    text: str
    data: dict = field(default_factory=dict)


@dataclass
class ServiceRun:
    """The launcher's bookkeeping of one service."""

    spec: ServiceSpec
    process: ManagedProcess
    state: State = State.PENDING
    starts: int = 0
    restart_times_s: list[float] = field(default_factory=list)
    next_start_at_s: float = 0.0
    alive_at_s: float | None = None
    token_lost_at_s: float | None = None
    startup_timed_out: bool = False
    stall_restart: bool = False  # stopped by the launcher because it made no progress
    exit_codes: list[int] = field(default_factory=list)
    pids: list[int] = field(default_factory=list)


def new_run_dir(root: Path | str | None = None) -> Path:
    """``root/<YYYYmmdd-HHMMSS>`` (default root: ``runs``, or ``$BINPICK_RUNS_DIR``), with a ``-N``
    suffix if that folder exists."""
    root = Path(root) if root is not None else runs_root()
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    path = root / stamp
    n = 1
    while path.exists():
        path = root / f"{stamp}-{n}"
        n += 1
    return path


class Launcher:
    """Supervises the services of one :class:`Deployment`.

    Library use::

        launcher = Launcher(load_deployment("deploy/cell.json"))
        launcher.start()            # router session, then each service until alive
        launcher.run()              # supervise until request_stop() (or a critical service fails)
        # or drive it yourself: while ...: launcher.poll(); then launcher.stop()
    """

    def __init__(self, deployment: Deployment, run_dir: Path | str | None = None,
                 out: Callable[[str], None] | None = None, tail_lines: int = 12):
        self.deployment = deployment
        self.run_dir = Path(run_dir) if run_dir is not None else new_run_dir()
        self.events: list[LaunchEvent] = []
        self.failed: str | None = None          # why the deployment failed (a critical service gave up)
        self.stop_requested = threading.Event()
        self._out = out if out is not None else _print
        self._tail_lines = tail_lines
        self._t0 = time.monotonic()
        self._changes: queue.SimpleQueue[tuple[str, bool]] = queue.SimpleQueue()
        self._stopping = False
        self._session = None
        self._watcher: AliveWatcher | None = None
        self._progress: ProgressProbe | None = None
        self.stalls = StallWatch()
        self._log = None
        self.runs: dict[str, ServiceRun] = {}

    # ---------------------------------------------------------------- lifecycle

    def start(self, wait: bool = True) -> None:
        """Open the cell's session, then start each service in order.

        With ``wait``, each service must be alive before the next starts; raises
        :class:`LaunchError` if a critical one never comes alive (after its restarts).
        """
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._log = open(self.run_dir / "launcher.log", "a", buffering=1)
        d = self.deployment
        router = d.router_service()
        if d.security is not None:
            self._ensure_keystore()
        for spec in ((router,) if router is not None else ()) + d.services:
            command = spec.command(d.cell, self.run_dir, d.deploy_dir)
            env = spec.environment(d.cell, self.run_dir, d.deploy_dir)
            process = ManagedProcess(command, self.run_dir / f"{spec.name}.log", env, spec.cwd)
            self.runs[spec.name] = ServiceRun(spec, process)
        self._write_plan()
        # A secure cell's router runs in a process of its own (the embedded one, or a router the
        # file lists first, as the two-host files do): it must be up before the launcher connects.
        first = next(iter(self.runs.values()))
        if router is not None or (d.security is not None and first.spec.liveliness is None and first.spec.zenoh is None):
            self._spawn(first, time.monotonic())
        self._open_session()
        for run in self.runs.values():
            if self.stop_requested.is_set():
                return
            if run.starts:
                continue
            self._spawn(run, time.monotonic())
            if wait:
                self._poll_until(lambda: run.state in (State.ALIVE, State.EXITED, State.FAILED))
                if run.state == State.FAILED and run.spec.critical:
                    raise LaunchError(f"{run.spec.name} did not come up: {self.failed}")
        if wait and not self.stop_requested.is_set():
            up = [name for name, run in self.runs.items() if run.state == State.ALIVE]
            self._say("launcher", "alive", f"{len(up)} of {len(self.runs)} services alive ({', '.join(up)}); Ctrl-C stops them")

    def wait_alive(self, names: Iterable[str] | None = None, timeout_s: float = 30.0) -> bool:
        """Supervise until the named services (default: all) are alive; False on timeout or failure."""
        wanted = list(names) if names is not None else list(self.runs)
        deadline = time.monotonic() + timeout_s
        ok = lambda: all(self.runs[n].state == State.ALIVE for n in wanted)  # noqa: E731
        self._poll_until(lambda: ok() or time.monotonic() > deadline)
        return ok()

    def run(self, stop: threading.Event | None = None, poll_s: float = 0.05) -> int:
        """Supervise until ``stop`` (default :attr:`stop_requested`) is set or a critical service fails.

        Stops everything before returning; returns 0, or 1 if a critical service failed.
        """
        stop = stop or self.stop_requested
        while not stop.is_set() and self.failed is None:
            self.poll()
            stop.wait(poll_s)
        self.stop()
        return 1 if self.failed else 0

    def request_stop(self) -> None:
        """Safe from a signal handler or another thread: makes :meth:`run` and :meth:`start` return."""
        self.stop_requested.set()

    def stop(self) -> None:
        """SIGINT to every running service, SIGTERM after the grace period, then SIGKILL; then close the session."""
        if self._stopping:
            return
        self._stopping = True
        runs = list(reversed(list(self.runs.values())))  # last started, first stopped
        for run in runs:
            if run.state == State.BACKOFF:
                run.state = State.STOPPED
                self._say(run.spec.name, "stopped", "stopped (restart cancelled)")
        groups = [[run] for run in runs] if self.deployment.shutdown.order == "reverse" else [runs]
        for group in groups:
            self._stop_group(group)
        self._close()

    def _stop_group(self, group: list[ServiceRun]) -> None:
        now = time.monotonic()
        grace = self._grace()
        for run in group:
            if run.process.running:
                if not run.process.stopping:
                    run.process.begin_stop(now, grace)
                self._say(run.spec.name, "signal", f"stopping (SIGINT to pid {run.process.pid})", signal="SIGINT")
        deadline = now + sum(grace) + 5.0
        while any(r.process.running for r in group) and time.monotonic() < deadline:
            self.poll()
            time.sleep(0.02)
        self.poll()
        for run in group:
            if run.process.running:
                self._say(run.spec.name, "stopped", f"pid {run.process.pid} still running after SIGKILL")

    def _close(self) -> None:
        if self._progress is not None:
            self._progress.close()
            self._progress = None
        if self._watcher is not None:
            try:
                self._watcher.undeclare()
            except Exception:
                pass
        if self._session is not None:
            close_session(self._session)
            self._session = None
        withdraw(self.run_dir)
        self._say("launcher", "stopped", f"all stopped; logs in {self.run_dir}")
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> "Launcher":
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ---------------------------------------------------------------- supervision

    def poll(self) -> None:
        """One supervision step: liveliness changes, exits, startup timeouts, escalation, due restarts."""
        now = time.monotonic()
        self._drain_liveliness(now)
        for run in self.runs.values():
            process = run.process
            if run.state in (State.STARTING, State.ALIVE):
                code = process.poll()
                if code is not None:
                    self._on_exit(run, code, now)
                    continue
                if run.state == State.STARTING and not process.stopping and now - process.started_at_s > run.spec.startup_timeout_s:
                    run.startup_timed_out = True
                    self._say(run.spec.name, "not_alive",
                              f"not alive within {run.spec.startup_timeout_s:g} s: stopping pid {process.pid}")
                    process.begin_stop(now, self._grace())
                if run.token_lost_at_s is not None and now - run.token_lost_at_s > 1.0:
                    run.token_lost_at_s = None
                    self._say(run.spec.name, "token_lost", f"liveliness token vanished while pid {process.pid} still runs")
                sig = process.escalate(now)
                if sig is not None:
                    self._say(run.spec.name, "signal", f"still running after the grace period: {sig.name}", signal=sig.name)
            elif run.state == State.BACKOFF and now >= run.next_start_at_s and not self._stopping:
                self._spawn(run, now)
        self._check_progress(now)

    def _check_progress(self, now: float) -> None:
        """Report a service that is alive but makes no progress; restart it if that lasts."""
        if self._progress is None or self._stopping:
            return
        for token, (progressed, waiting) in self._progress.observe().items():
            run = self._run_by_token(token)
            if run is None or run.state != State.ALIVE or run.process.stopping:
                continue
            if run.alive_at_s is None or now - run.alive_at_s < self.stalls.restart_s:
                self.stalls.reset(token, now)  # still settling in after its start
                continue
            pid = run.process.pid
            verdict = self.stalls.update(token, now, progressed, waiting, main_thread_cpu_s(pid), lambda: run_queue_wait_s(pid))
            if verdict == "starved":
                self._say(run.spec.name, "starved", f"no progress for {self.stalls.stalled_for_s(token, now) * 1e3:.0f} ms "
                          f"while work waits, its threads waiting for a CPU most of that time (pid {pid})")
            elif verdict == "stall":
                self._say(run.spec.name, "stalled", f"alive but no progress for {self.stalls.stalled_for_s(token, now) * 1e3:.0f} ms "
                          f"while work waits (pid {pid})")
            elif verdict == "resumed":
                self._say(run.spec.name, "resumed", f"progressing again (pid {pid})")
            elif verdict == "restart":
                run.stall_restart = True
                self._say(run.spec.name, "stall_restart", f"no progress for {self.stalls.stalled_for_s(token, now):.1f} s: stopping pid {pid} to restart it")
                run.process.begin_stop(now, self._grace())

    def _poll_until(self, done: Callable[[], bool], poll_s: float = 0.02) -> None:
        while not done() and not self.stop_requested.is_set():
            self.poll()
            if done():
                return
            self.stop_requested.wait(poll_s)

    def _drain_liveliness(self, now: float) -> None:
        while True:
            try:
                name, up = self._changes.get_nowait()
            except queue.Empty:
                return
            run = self._run_by_token(name)
            if run is None:
                continue
            if up:
                run.token_lost_at_s = None
                if run.state == State.STARTING:
                    run.state = State.ALIVE
                    run.alive_at_s = now
                    self._say(run.spec.name, "alive", f"alive after {now - run.process.started_at_s:.2f} s")
            elif run.state == State.ALIVE:
                run.token_lost_at_s = now  # reported in poll() if the process does not exit first

    def _on_exit(self, run: ServiceRun, code: int, now: float) -> None:
        name = run.spec.name
        run.exit_codes.append(code)
        run.token_lost_at_s = None
        if self._stopping:
            run.state = State.STOPPED
            sent = run.process.signals_sent
            how = f" after {sent[-1].name}" if sent and code != -sent[-1] else ""
            what = "stopped" if sent else "exited during shutdown"
            self._say(name, "stopped", f"{what} ({describe_exit(code)}{how})", code=code,
                      signals=[s.name for s in sent])
            return
        ran_s = now - run.process.started_at_s
        crashed = code != 0 or run.startup_timed_out or run.stall_restart
        if crashed:
            tail = run.process.tail(self._tail_lines)
            text = f"crashed ({describe_exit(code)}) after {ran_s:.2f} s; last lines of {run.process.log_path}:"
            text += "".join(f"\n    | {line}" for line in tail)
            self._say(name, "crashed", text, code=code)
        else:
            self._say(name, "exited", f"exited normally after {ran_s:.2f} s", code=code)
        run.startup_timed_out = False
        run.stall_restart = False
        restart = run.spec.restart == "always" or (run.spec.restart == "on-crash" and crashed)
        if not restart:
            run.state = State.FAILED if crashed else State.EXITED
            if crashed:
                self._fail(run, f"{name} crashed and its restart mode is {run.spec.restart!r}")
            return
        policy = self.deployment.restart_policy
        delay = policy.delay_s(run.restart_times_s, now)
        if delay is None:
            run.state = State.FAILED
            self._say(name, "gave_up", f"giving up: {policy.recent(run.restart_times_s, now)} restarts within {policy.window_s:g} s")
            self._fail(run, f"{name} gave up after {policy.max_restarts} restarts within {policy.window_s:g} s")
            return
        run.state = State.BACKOFF
        run.next_start_at_s = now + delay
        k = policy.recent(run.restart_times_s, now) + 1
        self._say(name, "restart_scheduled",
                  f"restarting in {delay:.2f} s (restart {k} of at most {policy.max_restarts} within {policy.window_s:g} s)",
                  delay_s=delay, restart=k)

    def _fail(self, run: ServiceRun, why: str) -> None:
        if run.spec.critical and self.failed is None:
            self.failed = why

    def _spawn(self, run: ServiceRun, now: float) -> None:
        restart = run.starts > 0
        if restart:
            run.restart_times_s.append(now)
        run.starts += 1
        banner = f"start {run.starts} at {datetime.now().isoformat(timespec='milliseconds')}"
        try:
            pid = run.process.spawn(banner)
        except OSError as exc:  # e.g. the command does not exist: as good as a crash with code 127
            self._say(run.spec.name, "crashed", f"cannot start {run.process.argv[0]}: {exc.strerror}")
            run.state = State.FAILED
            self._fail(run, f"{run.spec.name} cannot start: {exc.strerror}")
            return
        run.pids.append(pid)
        run.alive_at_s = None
        run.state = State.STARTING
        verb = f"restarted (restart {len(run.restart_times_s)})" if restart else "started"
        self._say(run.spec.name, "started", f"{verb}, pid {pid}, log {run.process.log_path}", pid=pid, restart=restart)
        if run.spec.liveliness is None:
            run.state = State.ALIVE
            run.alive_at_s = now
            self._say(run.spec.name, "alive", "running (no liveliness token to wait for)")
        elif self._watcher is not None and run.spec.liveliness in self._watcher.alive() and not restart:
            self._say(run.spec.name, "started", f"note: a token {run.spec.liveliness!r} was already alive in cell {self.deployment.cell}")

    # ---------------------------------------------------------------- helpers

    def _ensure_keystore(self) -> None:
        """A secure cell's keystore: made on first launch (if the deployment allows), else checked."""
        from binpick.security.certs import Keystore, init_keystore
        from binpick.security.identities import IDENTITIES

        sec = self.deployment.security
        store = Keystore(sec.keystore)
        if not store.ca_cert.exists():
            if not sec.create:
                raise LaunchError(f"keystore {sec.keystore} has no CA: make one with binpick certs init {sec.keystore} "
                                  "(and copy it to every host of the cell)")
            init_keystore(sec.keystore, self.deployment.cell, sec.router_hosts)
            self._say("launcher", "started", f"made a keystore for the cell in {sec.keystore} (a CA and {len(IDENTITIES)} identities)")
        for spec in self.deployment.services:
            if spec.zenoh is not None and spec.zenoh.identity is not None:
                store.check(spec.zenoh.identity)

    def _open_session(self) -> None:
        d = self.deployment
        if d.security is not None:
            from binpick.security.session import ROUTER_WAIT_MS, client_settings

            # the launcher only watches liveliness: the viewer's rights are all it needs
            settings = client_settings(d.security.keystore, "viewer", (d.router.endpoint,), wait_ms=ROUTER_WAIT_MS)
            where = "its own process" if d.router.embedded else "not embedded"
            what = f"viewer identity, a mutual-TLS client of the router at {d.router.endpoint} ({where})"
        elif d.router.embedded:
            settings = ZenohSettings(mode="router", connect=(), listen=(d.router.endpoint,), config_file=d.router.config)
            what = f"embedded router listening on {d.router.endpoint}"
        else:
            z = d.zenoh
            settings = ZenohSettings(mode=z.mode, connect=z.connect or (d.router.endpoint,),
                                     listen=z.listen or ZenohSettings().listen, config_file=z.config)
            what = f"{z.mode} session connected to {list(settings.connect)} (router not embedded)"
        self._session = open_session(settings)
        self._watcher = AliveWatcher(self._session, d.cell, on_change=lambda name, up: self._changes.put((name, up)))
        self._progress = ProgressProbe(self._session, d.cell)
        announce(self.run_dir, d.router.endpoint, d.cell, self._viewer_config())
        self._say("launcher", "started", f"{what}; cell {d.cell}; run folder {self.run_dir}")

    def _viewer_config(self) -> Path | None:
        """A secure cell: the viewer's TLS client config in the run folder, which the tools that
        find this cell through runs/latest connect with (binpick status, get)."""
        if self.deployment.security is None:
            return None
        from binpick.security.session import client_config

        path = self.run_dir / "viewer.json5"
        config = client_config(self.deployment.security.keystore, "viewer", (self.deployment.router.endpoint,))
        path.write_text("// the viewer's mutual-TLS client config for this run's cell (binpick status, get)\n"
                        + json.dumps(config, indent=2) + "\n")
        return path

    def _grace(self) -> tuple[float, float]:
        return (self.deployment.shutdown.sigint_grace_s, self.deployment.shutdown.sigterm_grace_s)

    def _run_by_token(self, token: str) -> ServiceRun | None:
        for run in self.runs.values():
            if run.spec.liveliness == token:
                return run
        return None

    def _write_plan(self) -> None:
        plan = {
            "source": str(self.deployment.source) if self.deployment.source else None,
            "cell": self.deployment.cell,
            "router": {"embedded": self.deployment.router.embedded, "endpoint": self.deployment.router.endpoint},
            "services": {
                name: {"argv": run.process.argv, "env": run.process.env, "liveliness": run.spec.liveliness,
                       "restart": run.spec.restart}
                for name, run in self.runs.items()
            },
        }
        (self.run_dir / "deployment.json").write_text(json.dumps(plan, indent=2) + "\n")

    def _say(self, service: str, kind: str, text: str, **data) -> None:
        t_s = time.monotonic() - self._t0
        self.events.append(LaunchEvent(t_s, service, kind, text, data))
        line = f"[launch {t_s:8.3f}s] {service:<12} {text}"
        self._out(line)
        if self._log is not None:
            self._log.write(line + "\n")

    def pids(self) -> dict[str, list[int]]:
        """Every pid each service has had, oldest first."""
        return {name: list(run.pids) for name, run in self.runs.items()}

    @property
    def t0_s(self) -> float:
        """The monotonic time that events' ``t_s`` count from."""
        return self._t0

    def states(self) -> dict[str, State]:
        return {name: run.state for name, run in self.runs.items()}


def _print(line: str) -> None:
    print(line, flush=True, file=sys.stdout)
