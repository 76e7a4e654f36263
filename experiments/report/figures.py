"""The README's figures, one ``FigureSpec`` each: the command that measures it (at its stated size and
at ``--quick`` size), the configuration that determines it, and how to read its values from the
JSON the command writes. Adding a figure is adding one entry to ``FIGURES``.

``config_hash`` is the one function that hashes a figure's configuration. For an experiment it is
the hash the experiment itself prints (both go through the experiment's ``config_parts`` and
``experiments.frozen.freeze``); for a benchmark it covers the command's arguments (less ``--out``)
and the settings files and objects the benchmark builds, so a hash check needs no rerun.
"""
from __future__ import annotations

import contextlib
import hashlib
import io
from dataclasses import dataclass
from typing import Callable

import numpy as np

from experiments.evaluator import wilson_interval
from experiments.frozen import REPO, freeze, service_models


@dataclass(frozen=True)
class Measured:
    """A figure read from its command's JSON: named values, the count they were measured over, and
    the README's text for them."""

    values: dict[str, dict]
    count: int
    count_of: str
    text: str


@dataclass(frozen=True)
class FigureSpec:
    name: str
    what: str  # the README's "what" column
    argv: tuple[str, ...]  # at the README's stated size
    quick_argv: tuple[str, ...]  # small sizes, for ``binpick report --quick``
    config: Callable[[list[str]], dict]  # argv -> the parts ``freeze`` hashes
    extract: Callable[[dict], Measured]  # the command's JSON -> values
    json_name: str | None = None  # None: ``--out`` names the JSON file; else --out is a folder holding it
    long: bool = False  # an hour or more at the stated size
    # exit codes of a command that measured its figure: a campaign that judges its cases exits 1
    # when one fails, and that is its figure, not a failed run
    measured_exit_codes: tuple[int, ...] = (0,)


def strip_out(argv: list[str] | tuple[str, ...]) -> list[str]:
    """argv without ``--out VALUE`` / ``--out=VALUE``: where a command writes does not determine its figure."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--out":
            skip = True
        elif not a.startswith("--out="):
            out.append(a)
    return out


def config_hash(spec: FigureSpec, argv: list[str] | tuple[str, ...]) -> str:
    """The 16-hex-digit hash of what determines ``spec``'s figure when measured by ``argv``."""
    return freeze(**spec.config(strip_out(argv)))[1]


# -- what determines a figure ------------------------------------------------------------------
def _file_sha256(relpath: str) -> str | None:
    p = REPO / relpath
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.exists() else None


def _files(*relpaths: str) -> dict[str, str | None]:
    return {p: _file_sha256(p) for p in relpaths}


def _vision_params():
    """The vision timing's parameters: it times outer grasps."""
    from experiments.frozen import outer_grasp_vision
    from services.vision.algorithm.params import VisionParams

    return outer_grasp_vision(VisionParams())


def _controller(known_parts: bool = True):
    from experiments.frozen import unknown_object_controller
    from services.estimation.config import ControllerConfig

    config = ControllerConfig.load(None, [])
    return config if known_parts else unknown_object_controller(config)


def _emulator() -> dict:
    from sim.config import EmulatorConfig

    return EmulatorConfig().to_dict()


def _arm():
    from binpick.robot import RX60

    return RX60


def _package_version(name: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


CELL_FILES = ("config/cell.json", "config/grippers/parallel_jaw.json")


def bench_config(*parts: Callable[[], tuple[str, object]]) -> Callable[[list[str]], dict]:
    """A benchmark's configuration: its argv, its script (``bench/NAME.py``: what it times and how),
    and, by name, the objects and files it builds on."""

    def config(argv: list[str]) -> dict:
        script = f"bench/{argv[2]}.py"
        return {"command": list(argv), "script": {script: _file_sha256(script)}, **dict(p() for p in parts)}

    return config


# the parts a benchmark's configuration names (each looked up when hashed); the benchmarks' cells
# and vision timings ask for outer grasps only, so the fields only inner grasps and the known-part
# program read are left out of VISION, CELL_CONTROLLER and SERVICES (a change to them leaves these
# figures current)
def VISION() -> tuple[str, object]:
    return "vision", _vision_params()


def CONTROLLER() -> tuple[str, object]:
    return "controller", _controller()


def CELL_CONTROLLER() -> tuple[str, object]:
    """The controller of a benchmark's cell, which runs the unknown-object program."""
    return "controller", _controller(known_parts=False)


def EMULATOR() -> tuple[str, object]:
    return "emulator", _emulator()


def ARM() -> tuple[str, object]:
    return "arm", _arm()


def CELL() -> tuple[str, object]:
    return "files", _files(*CELL_FILES)


def SERVICES() -> tuple[str, object]:
    return "service_models", service_models(inner_grasps=False)


def ZENOH() -> tuple[str, object]:
    return "eclipse-zenoh", _package_version("eclipse-zenoh")


def experiment_config(module: str) -> Callable[[list[str]], dict]:
    """An experiment's own configuration parts (``binpick experiment NAME ARGS``), as it freezes them."""

    def config(argv: list[str]) -> dict:
        import importlib

        m = importlib.import_module(module)
        try:
            with contextlib.redirect_stderr(io.StringIO()):
                args = m.build_parser().parse_args(argv[3:])
        except SystemExit:
            # a command the experiment no longer takes (a figure measured before its options
            # changed): its hash can be no current one, so the figure reads stale
            return {"command_no_longer_parses": list(argv)}
        return m.config_parts(args)

    return config


# -- values ------------------------------------------------------------------------------------
def value(x: float | None, unit: str, n: int | None = None) -> dict:
    return {"value": None if x is None else float(x), "unit": unit, **({"n": int(n)} if n is not None else {})}


def rate(successes: int, n: int) -> dict:
    """A rate with its 95% Wilson interval and the count it was measured over."""
    lo, hi = wilson_interval(int(successes), int(n))
    p = successes / n if n else None
    if p is not None:  # at 0 or n of n rounding leaves an end a hair inside the rate
        lo, hi = min(lo, p), max(hi, p)
    return {"value": p, "unit": "rate", "ci95": [lo, hi], "successes": int(successes), "n": int(n)}


def _pct(r: dict) -> str:
    return f"{100 * r['value']:.1f}% [{100 * r['ci95'][0]:.1f}, {100 * r['ci95'][1]:.1f}]" if r["value"] is not None else "-"


def _g(x: float | None, digits: int = 3) -> str:
    """``digits`` significant digits, whole numbers from 10**digits on (no exponent)."""
    if x is None:
        return "-"
    return f"{x:.0f}" if abs(x) >= 10**digits else f"{x:.{digits}g}"


def microbench(data: dict) -> Measured:
    """``bench/_microbench.py``'s JSON (kinematics, estimation): median and p99 per call of every step."""
    values, parts, calls = {}, [], 0
    for name, r in data["results"].items():
        values[f"{name} median"] = value(r["median_us"], "us", r["calls"])
        values[f"{name} p99"] = value(r["p99_us"], "us", r["calls"])
        parts.append(f"{name} {_g(r['median_us'])} µs (p99 {_g(r['p99_us'])})")
        calls = max(calls, r["calls"])
    return Measured(values, calls, "calls per step", "median per call: " + "; ".join(parts))


def _hard_frames(data: dict) -> tuple[dict, str]:
    """The hard-frame fixture's pose times, when the bench ran on it too (``--source ...,hard``)."""
    hard = data.get("sources", {}).get("hard")
    if not hard:
        return {}, ""
    f = hard["figures"]
    values = {"hard frames pose median": value(f["pose_ms"]["median"], "ms", f["pose_ms"]["n"]),
              "hard frames pose p99": value(f["pose_ms"]["p99"], "ms", f["pose_ms"]["n"])}
    return values, (f"; on the hard-frame fixture (late-pile and no-pose requests) pose median "
                    f"{_g(f['pose_ms']['median'], 2)} ms, p99 {_g(f['pose_ms']['p99'], 2)} ms")


def vision(data: dict) -> Measured:
    # the bench's JSON holds one entry per --source (older ones: the figures at the top)
    f = data["figures"] if "figures" in data else data["sources"]["emulator"]["figures"]
    statuses = f["statuses_per_frame_set"]
    sets = sum(statuses.values())
    values = {
        "pose median": value(f["pose_ms"]["median"], "ms", f["pose_ms"]["n"]),
        "pose p99": value(f["pose_ms"]["p99"], "ms", f["pose_ms"]["n"]),
        "correlation and maxima median": value(f["correlation_and_maxima_ms"]["median"], "ms"),
        "evaluation median": value(f["evaluation_ms"]["median"], "ms"),
        "bare correlation median": value(f["correlation_only_ms"]["median"], "ms"),
        "hypotheses per pose median": value(f["hypotheses"]["median"], "hypotheses"),
        "total median": value(f["total_ms"]["median"], "ms", f["total_ms"]["n"]),
        "total p99": value(f["total_ms"]["p99"], "ms", f["total_ms"]["n"]),
        "frame sets with a valid pose": rate(statuses.get("pose", 0), sets),
    }
    v = {k: x["value"] for k, x in values.items()}
    text = (f"pose median {_g(v['pose median'], 2)} ms, p99 {_g(v['pose p99'], 2)} ms (correlation + maxima "
            f"{_g(v['correlation and maxima median'], 2)} ms, evaluation {_g(v['evaluation median'], 2)} ms, bare correlation "
            f"{_g(v['bare correlation median'], 2)} ms; {_g(v['hypotheses per pose median'], 2)} hypotheses evaluated per pose, median); "
            f"with averaging and marker calibration median {_g(v['total median'], 2)} ms, p99 {_g(v['total p99'], 2)} ms; "
            f"a valid pose in {_pct(values['frame sets with a valid pose'])} of {sets} frame sets; paper 18 ms")
    hard_values, hard_text = _hard_frames(data)
    values.update(hard_values)
    return Measured(values, f["pose_ms"]["n"], "poses (frame sets x repeats)", text + hard_text)


def _latency(s: dict, name: str) -> tuple[dict, str]:
    lat = s.get("latency_ms", {})
    vals = {f"{name} p50": value(lat.get("p50"), "ms", s["received"]), f"{name} p99": value(lat.get("p99"), "ms", s["received"]),
            f"{name} delivered": rate(min(s["received"], s["sent"]), s["sent"])}
    return vals, f"p50 {_g(lat.get('p50'), 2)} ms, p99 {_g(lat.get('p99'), 2)} ms"


def transport_depth(data: dict) -> Measured:
    s = data["phases"]["depth_30hz"]["sensors/kinect/depth"]
    values, text = _latency(s, "depth")
    return Measured(values, s["received"], "frames", f"{text}; {_pct(values['depth delivered'])} of {s['sent']} frames delivered")


def transport_wrench(data: dict) -> Measured:
    alone = data["phases"]["wrench_500hz"]["sensors/jr3/wrench"]
    mixed = data["phases"]["wrench_500hz_with_depth_30hz"]["sensors/jr3/wrench"]
    va, _ = _latency(alone, "alone")
    vm, _ = _latency(mixed, "with depth")
    values = {**va, **vm}
    text = (f"p50 {_g(va['alone p50']['value'], 2)} / {_g(vm['with depth p50']['value'], 2)} ms, "
            f"p99 {_g(va['alone p99']['value'], 2)} / {_g(vm['with depth p99']['value'], 2)} ms")
    return Measured(values, min(alone["received"], mixed["received"]), "samples per phase", text)


def express(data: dict) -> Measured:
    values, n = {}, 0
    for mode in ("batched", "express"):
        r = data[mode]
        values[f"{mode} CPU per put"] = value(r["cpu_us_per_put"], "us")
        for q in ("p50", "p99"):
            values[f"{mode} latency {q}"] = value(r["latency_us"][q], "us", r["received"])
        values[f"{mode} delivered"] = rate(min(r["received"], r["expected"]), r["expected"])
        n = max(n, r["received"])
    v = {k: x["value"] for k, x in values.items()}
    text = (f"CPU per put {_g(v['batched CPU per put'], 2)} vs {_g(v['express CPU per put'], 2)} µs; latency p50 "
            f"{_g(v['batched latency p50'])} vs {_g(v['express latency p50'])} µs, p99 {_g(v['batched latency p99'])} vs "
            f"{_g(v['express latency p99'])} µs")
    return Measured(values, n, "messages received per mode", text)


def sim_rtf(data: dict) -> Measured:
    values = {f"{k} real-time factor": value(data[k]["real_time_factor"], "x") for k in
              ("sync", "threaded", "process", "realtime_process") if k in data}
    proc = data["process"]
    values["render median"] = value(proc["render_ms"]["median"], "ms", proc.get("depth_frames"))
    values["noise median"] = value(proc["noise_ms"]["median"], "ms", proc.get("depth_frames"))
    v = {k: x["value"] for k, x in values.items()}
    text = (f"{_g(v.get('sync real-time factor'))} with depth in the step, {_g(v.get('threaded real-time factor'))} rendering in a thread, "
            f"{_g(v.get('process real-time factor'))} in a child process (render {_g(v['render median'], 2)} ms, noise "
            f"{_g(v['noise median'], 2)} ms per frame, median); paced in real time {_g(v.get('realtime_process real-time factor'))}")
    return Measured(values, int(proc.get("depth_frames", 0)), "depth frames (child process run)", text)


def sim_service(data: dict) -> Measured:
    s = data["service_realtime_with_recorder"]
    values = {"real-time factor": value(s.get("real_time_factor"), "x", s.get("steps"))}
    values.update({f"cores {k}": value(c, "cores") for k, c in s["cores_by_service"].items()})
    cores = ", ".join(f"{k} {_g(c, 2)}" for k, c in s["cores_by_service"].items())
    return Measured(values, int(s.get("steps") or 0), "emulator steps",
                    f"real-time factor {_g(s.get('real_time_factor'), 2)}; cores used: {cores}")


def realtime(data: dict) -> Measured:
    values, parts, cycles = {}, [], 0
    for mode in ("pipelined", "sequential"):
        if mode not in data:
            continue
        p = data[mode]["pooled"]
        values[f"{mode} placed"] = rate(p["successes"], p["attempts"])
        values[f"{mode} dead time median"] = value(p["dead_time_ms_median"], "ms", p["cycles"])
        values[f"{mode} dead time mean"] = value(p["dead_time_ms_mean"], "ms", p["cycles"])
        values[f"{mode} cycle time median of runs"] = value(p["cycle_time_s_median_of_runs"], "s", p["runs"])
        values[f"{mode} drive faults"] = value(p["drive_faults"], "faults")
        cycles += p["cycles"]
        read = p.get("recordings_read_through")
        parts.append(f"{mode}: dead time per cycle pooled over {p['cycles']} cycles median {_g(p['dead_time_ms_median'], 2)} ms, "
                     f"mean {_g(p['dead_time_ms_mean'], 2)} ms; {p['successes']} of {p['attempts']} placed "
                     f"({_pct(rate(p['successes'], p['attempts']))}); cycle "
                     f"{_g(p['cycle_time_s_median_of_runs'], 4)} s; {p['drive_faults']} drive faults; {p['runs_failed']} runs failed"
                     + ("" if read is None else f"; recordings finalised and read through by mcap's reader: {read} of {p['runs'] - p['runs_failed']}")
                     + ("" if "host_stalls" not in p else
                        f"; the drives held for want of commands and the motion resumed {p['drive_holds_resumed']} times; "
                        f"the host stopped a CPU for over 20 ms {p['host_stalls']} times (longest {_g(p['host_stall_ms_max'], 3)} ms, "
                        f"steal {_g(p['steal_s'], 3)} s), {p['drive_faults_after_host_stall']} drive faults within 1 s after one"))
        if "host_stalls" in p:
            values[f"{mode} host stalls"] = value(p["host_stalls"], "stalls")
            values[f"{mode} holds resumed"] = value(p["drive_holds_resumed"], "holds")
    if data.get("busy_loops"):
        parts.insert(0, f"{data['busy_loops']} busy loops competing for the cores")
    if "cycle_time_ratio_pipelined_over_sequential" in data:
        gain = 1 - data["cycle_time_ratio_pipelined_over_sequential"]
        values["cycle time gain"] = value(gain, "fraction")
        parts.append(f"pipelining saves {100 * gain:.1f}% of the cycle")
    return Measured(values, cycles, "cycles, pooled over piles and modes", "; ".join(parts))


def control(data: dict) -> Measured:
    c = data["cycle_compute_ms"]
    n = data["cycles"]
    values = {"cycle compute median": value(c["p50"], "ms", n), "cycle compute p99": value(c["p99"], "ms", n),
              "cycle compute max": value(c["max"], "ms", n), "cycles over 2 ms": rate(data["deadline_overruns"], n),
              "drive fault recoveries": value(data["drive_fault_recoveries"], "recoveries"),
              "emulator real-time factor median": value(data["emulator"]["real_time_factor_median"], "x")}
    text = (f"median {_g(c['p50'])} ms, p99 {_g(c['p99'], 2)} ms, max {_g(c['max'], 3)} ms; {data['deadline_overruns']} of {n} "
            f"cycles over 2 ms ({_pct(values['cycles over 2 ms'])}); {data['drive_fault_recoveries']} drive-fault recoveries; "
            f"emulator real-time factor median {_g(data['emulator']['real_time_factor_median'], 2)}")
    return Measured(values, n, "controller cycles", text)


def faults(data: dict) -> Measured:
    t, cases = data["totals"], data["cases"]
    judged = [c for c in cases if "error" not in c]
    recoveries = [c["recovery_s"] for c in judged if c.get("recovery_s") is not None]
    values = {"cases passed": rate(t["passed"], t["cases"]), "crashes": value(t["crashes"], "crashes"),
              "stalls": value(t["stalls"], "stalls"), "messages lost": value(t["messages_lost"] + t["messages_lost_in_files"], "messages"),
              "drive faults": value(t["drive_faults"], "faults"), "slowest recovery": value(t["recovery_s_max"], "s"),
              "recordings decoded": value(float(t["recordings_ok"]), "all")}
    failed = ", ".join(f"{c['case']} ({_why_failed(c)})" for c in cases if not c.get("passed")) or "none"
    text = (f"{t['passed']} of {t['cases']} cases passed; {t['crashes']} crashes, {t['stalls']} stalls "
            f"({t.get('starved', 0)} times starved of CPU besides), "
            f"{t['messages_lost'] + t['messages_lost_in_files']} messages lost, {t['drive_faults']} drive faults; recovery median "
            f"{_g(float(np.median(recoveries)), 2) if recoveries else '-'} s, slowest {_g(t['recovery_s_max'], 3)} s; "
            f"recordings {'all decoded' if t['recordings_ok'] else 'NOT all decoded'}; failed: {failed}")
    return Measured(values, t["cases"], "fault cases", text)


def _why_failed(case: dict) -> str:
    if "error" in case:
        return case["error"]
    why = [f"{case[k]} {k.replace('_', ' ')}" for k in ("crashes", "stalls", "messages_lost", "drive_faults") if case.get(k)]
    if case.get("recovery_s") is None:
        why.append("no part placed after it")
    elif not why:
        why.append(f"recovery {case['recovery_s']:.1f} s")
    return ", ".join(why)


def unknown_objects(data: dict) -> Measured:
    values, parts, n = {}, [], 0
    for r in data["results"]:
        m = r["mode"]
        values[f"{m} success"] = rate(r["successes"], r["attempts"])
        values[f"{m} cycle time median"] = value(r["cycle_time_s_median"], "s")
        values[f"{m} dead time median"] = value(1e3 * r["dead_time_s_median"], "ms")
        values[f"{m} vision median"] = value(r["vision_ms_median"], "ms")
        values[f"{m} vision p99"] = value(r["vision_ms_p99"], "ms")
        n = max(n, r["attempts"])
        kinds = ", ".join(f"{k} {v['successes']}/{v['attempts']}" for k, v in r["by_kind"].items())
        parts.append(f"{m}: success {_pct(values[f'{m} success'])} of {r['attempts']} ({kinds}); cycle "
                     f"{_g(r['cycle_time_s_median'])} s, dead time median {_g(1e3 * r['dead_time_s_median'], 3)} ms, vision median "
                     f"{_g(r['vision_ms_median'], 2)} / p99 {_g(r['vision_ms_p99'], 2)} ms; parts left per pile median "
                     f"{_g(r['parts_left_median'], 2)}")
    if "cycle_time_gain" in data:
        values["cycle time gain"] = value(data["cycle_time_gain"], "fraction")
        parts.append(f"cycle {100 * data['cycle_time_gain']:.1f}% shorter pipelined")
    head = data["results"][0]
    clearing, text = clearing_values(head)
    values.update({f"{head['mode']} {k}": v for k, v in clearing.items()})
    parts.append(f"{head['mode']}, the bin: {text.split('; ', 1)[1]}")
    return Measured(values, n, "attempts per mode", "; ".join(parts) + "; paper 95.4%")


def _ratio_rate(value_: float, ci95: list[float], successes: int, n: int) -> dict:
    """A ratio of parts (removed / at the start) with the experiment's own (bootstrap over rounds) interval."""
    return {"value": value_, "unit": "rate", "ci95": list(ci95), "successes": int(successes), "n": int(n)}


def clearing_values(r: dict) -> tuple[dict, str]:
    """The clearing figures of ``experiments.clearing`` (both experiments' result dicts): grasp success,
    declutter rates, spills, how the rounds ended."""
    values = {"success": rate(r["successes"], r["attempts"]),
              "declutter": _ratio_rate(r["declutter_rate"], r["declutter_rate_ci95"], r["parts_removed"], r["parts_at_start"]),
              "declutter, parts that fit the jaws": _ratio_rate(r["declutter_rate_graspable"], r["declutter_rate_graspable_ci95"],
                                                               r["parts_removed_that_fit"], r["parts_fit_the_jaws"]),
              "spills": value(r["spills"], "parts", r["parts_at_start"]),
              "rounds cleared": value(r["rounds_cleared"], "rounds", r["rounds"])}
    ended = ", ".join(f"{k} {n}" for k, n in r["finish_reasons"].items()) or "-"
    text = (f"grasp success {_pct(values['success'])} of {r['attempts']}; declutter {_pct(values['declutter'])} "
            f"({r['parts_removed']} of {r['parts_at_start']}), of the parts that fit the jaws (<= {r['jaw_opening_mm']:.0f} mm) "
            f"{_pct(values['declutter, parts that fit the jaws'])}; {r['rounds_cleared']} of {r['rounds']} rounds cleared; "
            f"spills {r['spills']}; rounds ended: {ended}")
    return values, text


def clutter_removal(data: dict) -> Measured:
    r = data["result"]
    values, text = clearing_values(r)
    values["cycle time median"] = value(r["cycle_time_s_median"], "s")
    values["dead time median"] = value(1e3 * r["dead_time_s_median"], "ms")
    return Measured(values, r["attempts"], "attempts", f"{text}; cycle {_g(r['cycle_time_s_median'])} s, dead time median "
                                                        f"{_g(1e3 * r['dead_time_s_median'], 3)} ms; VGN 60.7% / 44.0% (pile)")


def piston_rods(data: dict) -> Measured:
    s = data["summary"]
    n = s["picks"]
    st = s.get("abs_angle_error_deg")
    values = {"|angle error| mean": value(s.get("angle_error_deg_mean"), "deg", st["n"] if st else 0),
              "|angle error| mean, centre of mass + jaw gap": value(s.get("angle_error_deg_mean_com_gap"), "deg"),
              "|angle error| mean, principal axes": value(s.get("angle_error_deg_mean_principal_axes"), "deg"),
              "|angle error| max": value(st["max"] if st else None, "deg"),
              "|mass error| mean": value(None if s.get("mass_error_pct_mean") is None else s["mass_error_pct_mean"] / 100, "fraction"),
              "centre of mass error mean": value(s.get("com_error_mm_mean"), "mm"),
              "seated": rate(s["seated"], n), "switched": rate(s["switched"], n),
              "rejected": value(s["rejected"], "picks"),
              "picks per attempt": rate(n, s["attempts"]),
              "transfer increase, every pick": value(None if s.get("transfer_increase_pct_all") is None else s["transfer_increase_pct_all"] / 100, "fraction"),
              "transfer increase without a switch": value(None if s.get("transfer_increase_pct_without_switch") is None
                                                          else s["transfer_increase_pct_without_switch"] / 100, "fraction"),
              "rods left in the bins": value(s["rods_left_in_bins"], "rods", s["rods_in_bins"]),
              "physically inconsistent estimates used": value(s["physically_inconsistent_used"], "estimates")}
    v = {k: x["value"] for k, x in values.items()}

    def pc(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:+.1f}%"

    text = (f"{n} picks from {s['bins']} bins of {s['rods_in_bins'] // max(s['bins'], 1)} rods ({n} of {s['attempts']} attempts lifted a rod; "
            f"{s['rods_left_in_bins']} of {s['rods_in_bins']} rods left in the bins); seated {_pct(values['seated'])} ({s['seated']}/{n}; "
            f"goal 97%); mean |angle error| about the approach axis {_g(v['|angle error| mean'], 2)} deg ({s['placement_method']}; "
            f"principal axes {_g(v['|angle error| mean, principal axes'], 2)}; goal 0.5, paper 2.7); mass error "
            f"{_g(None if v['|mass error| mean'] is None else 100 * v['|mass error| mean'], 2)}% (goal 0.25), centre of mass "
            f"{_g(v['centre of mass error mean'], 2)} mm (goal 0.5); transfer {pc(v['transfer increase, every pick'])} over every pick "
            f"(goal <= 10%; excited without a switch {pc(v['transfer increase without a switch'])}); rejected {s['rejected']}; "
            f"physically inconsistent estimates used {s['physically_inconsistent_used']}")
    return Measured(values, n, "picks", text)


# -- the registry: one entry per README figure, in the README's order -------------------------
FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("transport-depth", "transport latency, 640x480 depth at 30 Hz, between two processes",
               ("binpick", "bench", "transport"), ("binpick", "bench", "transport", "--duration", "3"),
               bench_config(ZENOH), transport_depth),
    FigureSpec("transport-wrench", "transport latency, 500 Hz wrench, alone / with depth on the link",
               ("binpick", "bench", "transport"), ("binpick", "bench", "transport", "--duration", "3"),
               bench_config(ZENOH), transport_wrench),
    FigureSpec("express", "500 Hz streams batched vs express, six per step to two subscriber processes",
               ("binpick", "bench", "express"), ("binpick", "bench", "express", "--rounds", "1", "--steps", "500"),
               bench_config(ZENOH), express),
    FigureSpec("vision", "vision, whole pose on emulator frames of the Fig. 8 piles and on the hard-frame fixture, the service's settings (one core)",
               ("binpick", "bench", "vision", "--source", "emulator,hard", "--seeds", "3"),
               ("binpick", "bench", "vision", "--source", "emulator,hard", "--seeds", "1", "--repeats", "3"),
               bench_config(VISION, EMULATOR, CELL), vision),
    FigureSpec("sim", "emulator real-time factor, 20-part pile, arm moving, depth at 30 Hz",
               ("binpick", "bench", "sim", "--service-seconds", "0"),
               ("binpick", "bench", "sim", "--seconds", "1", "--service-seconds", "0"),
               bench_config(EMULATOR, CELL), sim_rtf),
    FigureSpec("sim-service", "the cell in real time: emulator (+ render process), controller, vision and recorder as separate processes on 2 cores",
               ("binpick", "bench", "sim", "--service-seconds", "40"),
               ("binpick", "bench", "sim", "--seconds", "1", "--service-seconds", "10"),
               bench_config(EMULATOR, CELL_CONTROLLER, SERVICES, CELL), sim_service),
    FigureSpec("realtime", "the cell in real time (`binpick demo` per pile, the secure layout: mutual TLS, access control, the drives and the controller linked straight), all_mixed piles of 12, pipelined and sequential on the same piles, SCHED_FIFO",
               ("binpick", "bench", "realtime", "--seeds", "0-4", "--with-sequential"),
               ("binpick", "bench", "realtime", "--seeds", "0", "--with-sequential"),
               bench_config(EMULATOR, CELL_CONTROLLER, SERVICES, CELL), realtime, long=True),
    FigureSpec("realtime-starved", "the cell in real time as above, pipelined, with two busy loops (niceness 0, each in a session of its own) competing for the 2 cores",
               ("binpick", "bench", "realtime", "--seeds", "0-9", "--busy-loops", "2"),
               ("binpick", "bench", "realtime", "--seeds", "0", "--busy-loops", "2"),
               bench_config(EMULATOR, CELL_CONTROLLER, SERVICES, CELL), realtime, long=True),
    FigureSpec("kinematics", "kinematics and deflection model per call",
               ("binpick", "bench", "kinematics"), ("binpick", "bench", "kinematics", "--calls", "1000"),
               bench_config(ARM), microbench),
    FigureSpec("estimation", "estimator per 2 ms cycle (the steps of the online estimation, the stop rule)",
               ("binpick", "bench", "estimation"), ("binpick", "bench", "estimation", "--calls", "1000"),
               bench_config(CONTROLLER, ARM, CELL), microbench),
    FigureSpec("control", "controller cycle compute over 10 minutes of real-time work (piles of 20, a fresh cell per pile; SCHED_FIFO)",
               ("binpick", "bench", "control", "--duration", "600"), ("binpick", "bench", "control", "--duration", "60"),
               bench_config(EMULATOR, CELL_CONTROLLER, SERVICES, CELL), control, long=True),
    FigureSpec("faults", "fault campaign against the real-time cell (`binpick demo`'s layout): 17 cases of malformed input, floods, SIGSTOP and SIGKILL of each service, each from the start of an attempt",
               ("binpick", "bench", "faults"), ("binpick", "bench", "faults", "--cases", "baseline,command_3_positions"),
               bench_config(EMULATOR, CELL_CONTROLLER, SERVICES, CELL), faults, measured_exit_codes=(0, 1)),
    FigureSpec("unknown-objects", "unknown objects, 200 attempts on all_mixed piles of 12 (Section IV-A), in-process lockstep, pipelined",
               ("binpick", "experiment", "unknown-objects", "--attempts", "200", "--modes", "pipelined"),
               ("binpick", "experiment", "unknown-objects", "--attempts", "10", "--modes", "pipelined"),
               experiment_config("experiments.unknown_objects"), unknown_objects, json_name="summary.json", long=True),
    FigureSpec("unknown-objects-holdout", "unknown objects the project never tuned on: the held-out random meshes, piles of 12, 200 attempts, pipelined",
               ("binpick", "experiment", "unknown-objects", "--holdout", "--attempts", "200", "--modes", "pipelined"),
               ("binpick", "experiment", "unknown-objects", "--holdout", "--attempts", "10", "--modes", "pipelined"),
               experiment_config("experiments.unknown_objects"), unknown_objects, json_name="summary.json", long=True),
    FigureSpec("clutter-pile", "clutter removal, VGN's protocol: 40 rounds of 5 all_mixed parts poured as a pile",
               ("binpick", "experiment", "clutter-removal", "--scene", "pile", "--rounds", "40"),
               ("binpick", "experiment", "clutter-removal", "--scene", "pile", "--rounds", "2"),
               experiment_config("experiments.clutter_removal"), clutter_removal, json_name="summary.json", long=True),
    FigureSpec("clutter-packed", "clutter removal, VGN's protocol: 40 rounds of 5 all_mixed parts stood upright side by side (packed)",
               ("binpick", "experiment", "clutter-removal", "--scene", "packed", "--rounds", "40"),
               ("binpick", "experiment", "clutter-removal", "--scene", "packed", "--rounds", "2"),
               experiment_config("experiments.clutter_removal"), clutter_removal, json_name="summary.json", long=True),
    FigureSpec("clutter-12", "clutter removal, 10 rounds of 12 all_mixed parts poured as a pile (the bin-clearing goal's pile size)",
               ("binpick", "experiment", "clutter-removal", "--parts", "12", "--rounds", "10"),
               ("binpick", "experiment", "clutter-removal", "--parts", "12", "--rounds", "1"),
               experiment_config("experiments.clutter_removal"), clutter_removal, json_name="summary.json", long=True),
    *(FigureSpec(f"clutter-12-{short}", f"clutter removal, 10 rounds of 12 {pile} parts poured as a pile (the bin-clearing goal's pile types)",
                 ("binpick", "experiment", "clutter-removal", "--pile-type", pile, "--parts", "12", "--rounds", "10"),
                 ("binpick", "experiment", "clutter-removal", "--pile-type", pile, "--parts", "12", "--rounds", "1"),
                 experiment_config("experiments.clutter_removal"), clutter_removal, json_name="summary.json", long=True)
      for short, pile in (("metal", "mixed_metal"), ("toys", "toys"), ("rods", "identical_metal"))),
    FigureSpec("piston-rods", "known parts from full bins of 12 piston rods, picked until the program ends, >= 100 picks (Section IV-B)",
               ("binpick", "experiment", "piston-rods", "--picks", "100", "--jobs", "2", "--seed", "1000"),
               ("binpick", "experiment", "piston-rods", "--picks", "2", "--rods", "3", "--seed", "1000"),
               experiment_config("experiments.piston_rods"), piston_rods, json_name="piston_rods.json", long=True),
)

BY_NAME: dict[str, FigureSpec] = {f.name: f for f in FIGURES}
assert len(BY_NAME) == len(FIGURES), "figure names must be unique"
