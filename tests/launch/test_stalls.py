"""Alive is not enough: a stall (work waiting, no progress) is reported at 100 ms and restarted at 2 s."""
from __future__ import annotations

import time

from binpick import keys
from binpick.launch.progress import ProgressProbe, StallWatch
from binpick.msgs.v1 import robot_pb2
from binpick.transport import TypedPublisher


def test_stall_watch_reports_at_100_ms_restarts_at_2_s_and_sees_it_resume():
    w = StallWatch(report_s=0.1, restart_s=2.0)
    verdicts = []
    for i in range(300):  # 10 ms ticks: work waits from t = 0, progress never comes until t = 2.5 s
        t = 0.01 * i
        verdicts.append((round(t, 2), w.update("controller", t, progressed=t >= 2.5, work_waiting=True)))
    said = [(t, v) for t, v in verdicts if v is not None]
    assert said == [(0.1, "stall"), (2.0, "restart"), (2.5, "resumed")]


def test_a_service_computing_is_not_stalled_until_its_compute_limit():
    """Vision starved of CPU (two busy loops on the machine) takes seconds over a pose: while its
    compute thread's CPU time grows it is working, so no report and no restart before the limit;
    the idle thresholds count from when it stopped computing."""
    w = StallWatch(report_s=0.1, restart_s=2.0, report_s_by_service={"vision": 0.5}, compute_limit_s_by_service={"vision": 30.0})
    said = []
    for i in range(600):  # 10 ms ticks; a request waits from 0; CPU grows until 3 s, then the thread is stuck
        t = 0.01 * i
        verdict = w.update("vision", t, progressed=False, work_waiting=True, cpu_s=0.02 * min(i, 300))
        if verdict:
            said.append((round(t, 2), verdict))
    assert said == [(3.51, "stall"), (5.0, "restart")]  # 0.5 s and 2 s after the CPU stopped growing
    w = StallWatch(compute_limit_s_by_service={"vision": 30.0})
    said = [(round(0.05 * i, 2), v) for i in range(800)  # the launcher's 50 ms looks
            if (v := w.update("vision", 0.05 * i, progressed=False, work_waiting=True, cpu_s=0.01 * i))]
    assert said == [(30.0, "restart")]  # computing forever: restarted at the limit


def test_the_compute_grace_is_only_for_the_services_given_one():
    w = StallWatch(report_s=0.1, restart_s=2.0, compute_limit_s_by_service={"vision": 30.0})
    said = [(round(0.01 * i, 2), v) for i in range(300)
            if (v := w.update("controller", 0.01 * i, progressed=False, work_waiting=True, cpu_s=0.01 * i))]
    assert said == [(0.1, "stall"), (2.0, "restart")]  # a controller that sends no command stalls the arm


def test_the_main_thread_cpu_of_this_process_grows_while_it_computes():
    import os
    from binpick.launch.progress import main_thread_cpu_s
    before = main_thread_cpu_s(os.getpid())
    t_end = time.thread_time() + 0.05
    while time.thread_time() < t_end:
        pass
    assert main_thread_cpu_s(os.getpid()) > before
    assert main_thread_cpu_s(2 ** 22 + 7) is None  # no such process


def test_no_work_is_no_stall():
    w = StallWatch()
    assert all(w.update("vision", 0.05 * i, progressed=False, work_waiting=False) is None for i in range(100))


def test_the_probe_sees_a_controller_that_answers_no_step(peer_session):
    """The drives' own count of commands received (robot/state) is the controller's progress: it
    stands still, a stall; it grows, none, whether or not the commands themselves reach the watch
    (through a loaded launcher's router they came 110-250 ms late while the drives got each one)."""
    cell = "stallcell"
    probe = ProgressProbe(peer_session, cell)
    states = TypedPublisher(peer_session, keys.ROBOT_STATE, cell)
    watch = StallWatch()
    try:
        time.sleep(0.3)
        t0 = time.monotonic()
        said = []
        for i in range(150):  # 0.75 s of steps at 200 Hz, commands for the first 0.25 s only
            received = min(i, 50)
            states.put(robot_pb2.RobotState(header={"step": i}, commands_received=received))
            if i < 50:
                t_stopped = time.monotonic() - t0  # the last command reached the drives by then
            time.sleep(0.005)
            if i % 10 == 9:  # the launcher polls every 50 ms
                progressed, waiting = probe.observe()["controller"]
                verdict = watch.update("controller", time.monotonic() - t0, progressed, waiting)
                if verdict:
                    said.append((verdict, time.monotonic() - t0))
        assert [v for v, _ in said] == ["stall"]
        assert said[0][1] >= t_stopped + 0.1  # reported once no command came for 100 ms, not before
        # a restarted emulator counts from 0 again: progress, not a stall
        states.put(robot_pb2.RobotState(header={"step": 0}, commands_received=0))
        time.sleep(0.05)
        assert probe.observe()["controller"] == (True, True)
    finally:
        probe.close()


def test_the_probe_counts_a_vision_request_as_work_only_once_its_frames_are_in(peer_session):
    """On a starved machine the camera's frames come late: a request waits for vision only once n
    frames taken at or after the first stamp it allows have come, not while older frames arrive."""
    from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration

    from binpick.codec import set_stamp_ns
    from binpick.msgs.v1 import vision_pb2

    cell = "visionstall"
    probe = ProgressProbe(peer_session, cell)
    requests = TypedPublisher(peer_session, keys.VISION_REQUEST, cell)
    cameras = TypedPublisher(peer_session, keys.KINECT_CAMERA_INFO, cell)
    results = TypedPublisher(peer_session, keys.VISION_RESULT, cell)

    def frame(stamp_ns: int) -> None:
        info = CameraCalibration(width=640, height=480, K=[525.0, 0, 319.5, 0, 525.0, 239.5, 0, 0, 1])
        set_stamp_ns(info, stamp_ns)
        cameras.put(info)

    def waiting() -> bool:
        time.sleep(0.15)
        progressed, work = probe.observe()["vision"]
        return work

    try:
        time.sleep(0.3)
        requests.put(vision_pb2.GripperPoseRequest(header={"stamp_ns": 10_000_000_000}, n_frames=3,
                                                   min_frame_stamp_ns=9_900_000_000))
        assert not waiting()
        for stamp in (9_000_000_000, 9_500_000_000, 9_800_000_000):  # taken before the first frame allowed
            frame(stamp)
        assert not waiting()
        frame(9_950_000_000)
        frame(10_000_000_000)
        assert not waiting()  # two of the three frames
        frame(10_033_000_000)
        assert waiting()
        # asked again for the same frames (a timeout): they are still in
        requests.put(vision_pb2.GripperPoseRequest(header={"stamp_ns": 12_000_000_000}, n_frames=3,
                                                   min_frame_stamp_ns=9_900_000_000))
        assert waiting()
        results.put(vision_pb2.GripperPoseResult(request_stamp_ns=10_000_000_000))
        assert not waiting()
    finally:
        probe.close()


def test_the_watchers_own_stall_is_not_the_services():
    """A starved launcher that looks again only 2 s later has not seen 2 s without progress."""
    w = StallWatch(report_s=0.1, restart_s=2.0, report_s_by_service={}, compute_limit_s_by_service={})
    assert w.update("vision", 0.0, progressed=True, work_waiting=True) is None
    assert w.update("vision", 0.02, progressed=False, work_waiting=True) is None
    assert w.update("vision", 2.1, progressed=False, work_waiting=True) is None  # 0.095 s seen, not 2.1: a late look alone is no stall
    said = [(round(2.1 + 0.01 * i, 2), v) for i in range(1, 300)
            if (v := w.update("vision", 2.1 + 0.01 * i, progressed=False, work_waiting=True))]
    assert said == [(2.11, "stall"), (4.01, "restart")]  # once 0.1 s, then 2 s without progress were seen


def test_a_service_waiting_for_a_cpu_is_reported_starved_not_stalled():
    """The recorder reported "no progress for 150 ms" in fault cases on a loaded host: when its
    threads waited on the run queue for most of that time, the machine starved it; a stuck
    service sleeps, its run-queue wait stands still, and that is a stall. Both are restarted at 2 s."""
    def run(queue_wait_share: float) -> list:
        w = StallWatch(report_s=0.1, restart_s=2.0, report_s_by_service={}, compute_limit_s_by_service={})
        said, asked = [], []
        for i in range(50):  # the launcher's 50 ms looks; work waits from 0, no progress until 2.4 s
            t = 0.05 * i

            def queue_wait(t=t):
                asked.append(t)
                return queue_wait_share * t
            v = w.update("recorder", t, progressed=t >= 2.4, work_waiting=True, queue_wait_s=queue_wait)
            if v:
                said.append((round(t, 2), v))
        assert asked and max(asked) < 2.4  # read only while work waits without progress
        return said

    assert run(0.9) == [(0.1, "starved"), (2.0, "restart")]   # no "resumed": it never stalled
    assert run(0.0) == [(0.1, "stall"), (2.0, "restart"), (2.4, "resumed")]


def test_the_run_queue_wait_of_this_process_is_read():
    from binpick.launch.progress import run_queue_wait_s
    import os
    assert run_queue_wait_s(os.getpid()) >= 0.0
    assert run_queue_wait_s(None) is None
    assert run_queue_wait_s(2 ** 22 + 12345) is None  # no such process
