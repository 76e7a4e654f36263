"""One child process of a deployment: spawned in its own process group, logging to one file."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

# Escalation steps, in order, when a child is asked to stop.
ESCALATION = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)


class ManagedProcess:
    """A child whose stdout and stderr go to ``log_path`` (appended across restarts).

    The child leads its own process group (``start_new_session``), so a Ctrl-C on the launcher's
    terminal reaches only the launcher, and every signal the launcher sends reaches the child's
    own children too.
    """

    def __init__(self, argv: list[str], log_path: Path, env: dict[str, str] | None = None, cwd: Path | None = None):
        self.argv = argv
        self.log_path = log_path
        self.env = env
        self.cwd = cwd
        self.popen: subprocess.Popen | None = None
        self.started_at_s = 0.0
        self.signals_sent: list[signal.Signals] = []
        self._next_escalation_at_s: float | None = None
        self._run_offset = 0

    @property
    def pid(self) -> int | None:
        return self.popen.pid if self.popen is not None else None

    def spawn(self, banner: str) -> int:
        env = dict(os.environ)
        env.update(self.env or {})
        env.setdefault("PYTHONUNBUFFERED", "1")  # log lines reach the file as they are written
        with open(self.log_path, "ab") as log:
            self._run_offset = log.tell()  # this run's lines start here
            log.write(f"===== launcher: {banner}: {' '.join(self.argv)}\n".encode())
            log.flush()
            self.popen = subprocess.Popen(
                self.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=env, cwd=self.cwd, start_new_session=True,
            )
        self.started_at_s = time.monotonic()
        self.signals_sent = []
        self._next_escalation_at_s = None
        return self.popen.pid

    def poll(self) -> int | None:
        """Exit code if the child has exited (negative: killed by that signal), else None."""
        return self.popen.poll() if self.popen is not None else None

    @property
    def running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def send(self, sig: signal.Signals) -> bool:
        """Signal the child's process group; False if it is already gone."""
        if not self.running:
            return False
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            return False
        except PermissionError:  # the group leader is a zombie whose group is empty: signal the pid
            try:
                self.popen.send_signal(sig)
            except ProcessLookupError:
                return False
        self.signals_sent.append(sig)
        return True

    @property
    def stopping(self) -> bool:
        return self._next_escalation_at_s is not None

    def begin_stop(self, now_s: float, grace_s: tuple[float, float]) -> signal.Signals | None:
        """Send SIGINT and arm the escalation; returns the signal sent (None if already gone)."""
        self._grace_s = grace_s
        if not self.send(signal.SIGINT):
            return None
        self._next_escalation_at_s = now_s + grace_s[0]
        return signal.SIGINT

    def escalate(self, now_s: float) -> signal.Signals | None:
        """If the current grace period is over and the child still runs, send the next signal."""
        if self._next_escalation_at_s is None or now_s < self._next_escalation_at_s or not self.running:
            return None
        step = len(self.signals_sent)
        if step >= len(ESCALATION):
            return None
        sig = ESCALATION[step]
        if not self.send(sig):
            return None
        self._next_escalation_at_s = now_s + (self._grace_s[1] if sig == signal.SIGTERM else 1.0)
        return sig

    def tail(self, lines: int = 12, max_bytes: int = 16384) -> list[str]:
        """The last ``lines`` lines this run of the child wrote (after the launcher's banner line)."""
        try:
            with open(self.log_path, "rb") as log:
                log.seek(0, os.SEEK_END)
                size = log.tell()
                start = max(self._run_offset, size - max_bytes)
                log.seek(start)
                text = log.read().decode(errors="replace")
        except OSError:
            return []
        out = text.splitlines()
        if start == self._run_offset and out:
            out = out[1:]  # the banner
        return out[-lines:]


def describe_exit(code: int) -> str:
    """'exit code 3' or 'killed by SIGSEGV'."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"
