"""Alive is not enough: a service can hold its liveliness token and make no progress.

A **stall** is work waiting with no progress: the emulator steps and the controller sends no
command (the drives' count of commands received, in robot/state, stands still), a vision request
waits and vision publishes no result, the recorder's backlog stays above zero while it writes
nothing. :class:`StallWatch` is the pure rule (report after ``report_s`` without
progress, ask for a restart after ``restart_s``); :class:`ProgressProbe` observes the cell for it
without Python on Zenoh's threads: a one-slot ring channel per key, polled, tells whether a sample
came since the last poll, and the recorder's stats key gives its backlog and what it wrote.
"""
from __future__ import annotations

import os
import threading
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from binpick import codec, keys
from binpick.msgs.v1 import stats_pb2
from binpick.transport.queryable import get

REPORT_S = 0.1
RESTART_S = 2.0
# vision answers a request in 75-200 ms in the running cell (it waits for n new frames and computes):
# a report at 100 ms would name every request a stall
REPORT_S_BY_SERVICE = {"vision": 0.5}
# A service whose compute thread is using CPU is working, not stalled: vision starved of CPU by
# other work on the machine (two busy loops) took 1-4 s over a pose, and restarting it lost the
# pose and cost a 10 s start. Up to this long without a result, then it is restarted all the same.
COMPUTE_LIMIT_S_BY_SERVICE = {"vision": 30.0}
# the compute thread used CPU this recently: it is computing (the kernel counts CPU in 10 ms ticks)
COMPUTING_WITHIN_S = 0.5
# Looks at a service further apart than this are the watcher's own stall (a starved launcher
# polled every 2 s and restarted vision at its first look): the time beyond it is not counted.
# 1.5 of the launcher's 50 ms look periods, so that no late look alone makes a stall: at 0.25 s a
# starved launcher reported the recorder "no progress for 250 ms" (the cap) a dozen times a run,
# its own poll of the recorder's stats as late as its looks.
MAX_LOOK_GAP_S = 0.075
# A service whose threads waited on the CPU's run queue for at least this share of the time without
# progress was starved by the machine, not stuck: reported as "starved", not as a stall (a stuck
# thread sleeps). The restart rule still counts all of that time.
STARVED_SHARE = 0.5


@dataclass
class _Watched:
    last_progress_s: float
    reported: bool = False
    restarted: bool = False
    cpu_s: float | None = None          # the compute thread's CPU time at the last look
    last_cpu_change_s: float = -1e9     # when it last grew
    last_look_s: float | None = None
    queue_wait_base: tuple[float, float] | None = None  # (when, run-queue wait then) at the first look without progress
    starved: bool = False


def run_queue_wait_s(pid: int | None) -> float | None:
    """Time (s) the threads of a process have spent runnable but waiting for a CPU, summed over its
    threads (``/proc/PID/task/*/schedstat``, second field); None when it cannot be read."""
    if pid is None:
        return None
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    total_ns = 0
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/schedstat", "rb") as f:
                total_ns += int(f.read().split()[1])
        except (OSError, ValueError, IndexError):
            continue  # a thread that ended meanwhile
    return total_ns * 1e-9


def main_thread_cpu_s(pid: int | None) -> float | None:
    """CPU time (user + system, s) of a process's main thread, where a service computes (Zenoh's
    threads take the messages); None when it cannot be read (not Linux, the process gone)."""
    if pid is None:
        return None
    try:
        with open(f"/proc/{pid}/task/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class StallWatch:
    """Per service: how long work has waited without progress; says when to report and restart."""

    def __init__(self, report_s: float = REPORT_S, restart_s: float = RESTART_S, report_s_by_service: dict[str, float] | None = None,
                 compute_limit_s_by_service: dict[str, float] | None = None):
        self.report_s = report_s
        self.restart_s = restart_s
        self.report_s_by_service = dict(REPORT_S_BY_SERVICE if report_s_by_service is None else report_s_by_service)
        self.compute_limit_s_by_service = dict(COMPUTE_LIMIT_S_BY_SERVICE if compute_limit_s_by_service is None
                                               else compute_limit_s_by_service)
        self._watched: dict[str, _Watched] = {}

    def reset(self, service: str, now_s: float) -> None:
        """A (re)started service: its clock starts now."""
        self._watched[service] = _Watched(now_s)

    def update(self, service: str, now_s: float, progressed: bool, work_waiting: bool, cpu_s: float | None = None,
               queue_wait_s: Callable[[], float | None] | None = None) -> str | None:
        """``"stall"`` once the service has made no progress for report_s while work waited,
        ``"restart"`` once that reaches restart_s, ``"resumed"`` when a reported stall ends, else None.

        ``cpu_s``: the CPU time of the service's compute thread. For a service with a compute limit,
        time during which that grew is work, not a stall: the thresholds count from when it stopped
        growing, and only the compute limit counts all the time without progress.

        ``queue_wait_s``: reads the run-queue wait of the service's threads (asked only while work
        waits without progress). When they waited for a CPU for STARVED_SHARE of that time or more,
        the report is ``"starved"`` (once) instead of ``"stall"``; the restart comes all the same."""
        w = self._watched.setdefault(service, _Watched(now_s))
        if w.last_look_s is not None and now_s - w.last_look_s > MAX_LOOK_GAP_S:
            unseen = now_s - w.last_look_s - MAX_LOOK_GAP_S
            w.last_progress_s += unseen
            w.last_cpu_change_s += unseen
        w.last_look_s = now_s
        if cpu_s is not None:
            if w.cpu_s is not None and cpu_s > w.cpu_s:
                w.last_cpu_change_s = now_s
            w.cpu_s = cpu_s
        if progressed or not work_waiting:
            was = w.reported and not w.starved
            w.last_progress_s, w.reported, w.restarted, w.starved, w.queue_wait_base = now_s, False, False, False, None
            return "resumed" if was else None
        if queue_wait_s is not None and w.queue_wait_base is None:
            base = queue_wait_s()
            if base is not None:
                w.queue_wait_base = (now_s, base)
        waited = now_s - w.last_progress_s
        limit_s = self.compute_limit_s_by_service.get(service)
        if limit_s is not None:
            if waited >= limit_s and not w.restarted:
                w.restarted = True
                return "restart"
            if now_s - w.last_cpu_change_s <= COMPUTING_WITHIN_S:
                return None  # computing
            waited = now_s - max(w.last_progress_s, w.last_cpu_change_s)
        if waited >= self.restart_s and not w.restarted:
            w.restarted = True
            return "restart"
        if waited >= self.report_s_by_service.get(service, self.report_s) and not w.reported:
            w.reported = True
            w.starved = self._starved(w, now_s, queue_wait_s)
            return "starved" if w.starved else "stall"
        return None

    @staticmethod
    def _starved(w: _Watched, now_s: float, queue_wait_s: Callable[[], float | None] | None) -> bool:
        """Whether the service's threads waited for a CPU for STARVED_SHARE of the time since its
        first look without progress, or longer."""
        if queue_wait_s is None or w.queue_wait_base is None:
            return False
        since_s, base = w.queue_wait_base
        now_wait = queue_wait_s()
        return now_wait is not None and now_s > since_s and now_wait - base >= STARVED_SHARE * (now_s - since_s)

    def stalled_for_s(self, service: str, now_s: float) -> float:
        w = self._watched.get(service)
        return 0.0 if w is None else now_s - w.last_progress_s


class _Latest:
    """Whether a sample came on ``key`` since the last look (a one-slot ring: no callback, no queue)."""

    def __init__(self, session: zenoh.Session, key: str):
        self._sub = session.declare_subscriber(key, zenoh.handlers.RingChannel(1))

    def came(self) -> bool:
        came = False
        while self._sub.try_recv() is not None:
            came = True
        return came

    def undeclare(self) -> None:
        self._sub.undeclare()


class _DrivesCommands:
    """The controller's progress as the drives see it: whether the newest robot/state counts more
    commands received than the one before. The drives' own count, carried in the state that also
    says they stepped, keeps the watch's view consistent however late samples reach it: the
    controller's commands seen on their own key, through the launcher's router, came 110-250 ms late
    on a loaded machine while the drives got every one (they hold after 50 ms without one, and had
    not): a stall reported where there was none."""

    def __init__(self, session: zenoh.Session, key: str):
        self._sub = session.declare_subscriber(key, zenoh.handlers.RingChannel(1))
        self._received: int | None = None

    def look(self) -> tuple[bool, bool]:
        """(commands reached the drives since the last look, the drives stepped since)."""
        newest = None
        while (sample := self._sub.try_recv()) is not None:
            newest = sample
        if newest is None:
            return False, False
        try:
            received = int(codec.decode(keys.ROBOT_STATE.msg_type, newest.payload.to_bytes()).commands_received)
        except Exception:  # a malformed state is the controller's to count, not this watch's to judge
            return False, False
        progressed = received != self._received  # a new emulator counts from 0 again: progress too
        self._received = received
        return progressed, True

    def undeclare(self) -> None:
        self._sub.undeclare()


class ProgressProbe:
    """What each watched service has done since the last :meth:`observe`: (progressed, work_waiting)
    for the liveliness tokens ``controller``, ``vision`` and ``recorder``."""

    def __init__(self, session: zenoh.Session, cell: str, stats_period_s: float = 0.1):
        self._session = session
        self._cell = cell
        self._drives = _DrivesCommands(session, keys.ROBOT_STATE.key(cell))
        self._requests = session.declare_subscriber(keys.VISION_REQUEST.key(cell), zenoh.handlers.RingChannel(16))
        # camera info goes with every depth frame (small, unlike the frame): a request waits for
        # vision only once the frames it asks for (taken at or after its first allowed stamp) have
        # come, else it waits for the camera, whose frames come late on a starved machine
        self._frames = session.declare_subscriber(keys.KINECT_CAMERA_INFO.key(cell), zenoh.handlers.RingChannel(64))
        self._results = _Latest(session, keys.VISION_RESULT.key(cell))
        self._request: tuple[int, int] | None = None  # the waiting request: (first frame stamp allowed, frames it needs)
        self._usable_frames = 0
        self._recorder: list[tuple[float, int]] = []  # the recorder's (queue_backlog, recorded), newest last
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._stats_period_s = stats_period_s
        self._thread = threading.Thread(target=self._poll_recorder, name="progress-recorder", daemon=True)
        self._thread.start()

    def _poll_recorder(self) -> None:
        key = keys.stats_key("recorder", self._cell)
        while not self._stop.wait(self._stats_period_s):
            try:
                for reply in get(self._session, key, timeout_s=0.5):
                    if reply.ok is not None:
                        stats = codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes())
                        with self._lock:
                            self._recorder.append((stats.values.get("queue_backlog", 0.0), stats.counters.get("recorded", 0)))
            except Exception:  # the session closing, or a recorder not there: no figure this time
                continue

    def observe(self) -> dict[str, tuple[bool, bool]]:
        out = {"controller": self._drives.look()}
        answered = self._results.came()
        out["vision"] = (answered, self._vision_work_waiting(answered))
        with self._lock:
            seen, self._recorder = self._recorder, self._recorder[-1:]
        if len(seen) >= 2:  # progress: it wrote something; work: samples wait in its queue
            out["recorder"] = (seen[-1][1] > seen[0][1], seen[-1][0] > 0.0)
        return out

    def _vision_work_waiting(self, answered: bool) -> bool:
        """A request waits for vision once the frames it asks for are in: n frames at or after its
        first allowed stamp (as vision counts them). A reply ends the wait; a newer request starts one."""
        if answered:
            self._request = None
        while (sample := self._requests.try_recv()) is not None:
            try:
                req = codec.decode(keys.VISION_REQUEST.msg_type, sample.payload.to_bytes())
            except Exception:  # a malformed request is vision's to count, not work
                continue
            request = (int(req.min_frame_stamp_ns) or int(req.header.stamp_ns), int(req.n_frames) or 1)
            if self._request is None or request[0] != self._request[0]:
                self._usable_frames = 0  # a request asked again for the same frames keeps their count
            self._request = request
        while (sample := self._frames.try_recv()) is not None:
            try:
                stamp = codec.stamp_ns(codec.decode(keys.KINECT_CAMERA_INFO.msg_type, sample.payload.to_bytes()))
            except Exception:
                continue
            if self._request is not None and stamp >= self._request[0]:
                self._usable_frames += 1
        return self._request is not None and self._usable_frames >= self._request[1]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for sub in (self._drives, self._requests, self._results, self._frames):
            try:
                sub.undeclare()
            except Exception:
                pass
