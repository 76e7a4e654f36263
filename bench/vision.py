"""``binpick bench vision``: time per gripper pose (Algorithm 1), split as the paper splits it.

The paper: 18 ms per pose = 10 ms convolution and maxima search + 8 ms evaluation (3.6 GHz PC).
Here, single-threaded (cv2.setNumThreads(1), one BLAS thread), per pose:

- correlation_and_maxima: search image (downsampled height), M_d, kernel, correlation, maxima;
- evaluation: hypotheses evaluated until max_valid_poses are valid (orientation, d_a, tool);
- pose = the two together (the paper's figure); total = pose + n-frame averaging + marker calibration;
- the bare correlation alone (cv2.filter2D of the search image with K'_G, and of the full-resolution
  image with the full-resolution kernel, which takes OpenCV's DFT path), timed apart;
- hypotheses evaluated per pose; median and p99 of everything;
- as the cores are shared with other processes: thread CPU time per pose, and per frame set the
  best of its repeats (then median and p99 over the frame sets).

Frame sources (``--source``, one or more, comma-separated; figures per source):

- ``emulator``: the first frames of fresh Fig. 8 piles from the emulator (MuJoCo rendering);
- ``hard``: the frame sets of tests/fixtures/vision_hard_frames.mcap, requests of a lockstep run
  answered late in a pile or with no pose (tests/fixtures/make_vision_hard_frames.py), each with its
  request's excluded points and the RANSAC seed of its run;
- ``synthetic``: seeded synthetic piles (random boxes, standing and lying cylinders, rings) rendered
  analytically through the Kinect v1 model.

Algorithm 1 runs with the parameters the vision service uses (``params.service_params``: up to
three valid poses per frame set). ``bench_frames`` takes any list of uint16 depth frames with their
camera and extrinsics.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from binpick.cell.gripper import GripperGeometry, load_gripper  # noqa: E402
from binpick.geometry.camera import PinholeCamera  # noqa: E402
from services.vision.algorithm.cell_model import BinGeometry, CellModel  # noqa: E402
from services.vision.algorithm.kernel import GraspType, build_kernel  # noqa: E402
from services.vision.algorithm.params import VisionParams, service_params  # noqa: E402
from services.vision.algorithm.pipeline import GripperPoseEstimator  # noqa: E402
from services.vision.synthetic import cell_shapes, default_cell, random_pile, render_depth  # noqa: E402
from sim.sensors.kinect import KinectDepthModel  # noqa: E402


def _stats(x) -> dict[str, float]:
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return {"median": float("nan"), "p99": float("nan"), "max": float("nan"), "n": 0}
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max()), "n": int(a.size)}


# -- frame source: synthetic piles ------------------------------------------------------------
def synthetic_frame_sets(n_piles: int, n_parts: int, n_avg: int, seed: int) -> tuple[CellModel, list[list[np.ndarray]]]:
    """(cell, frame sets): n_piles seeded piles, each as n_avg Kinect frames (uint16 mm)."""
    cell, wall_h = default_cell()
    rng = np.random.default_rng(seed)
    model = KinectDepthModel(cell.camera, seed=seed)
    sets = []
    for k in range(n_piles):
        parts = random_pile(rng, cell.bin, n_parts)
        depth = render_depth(cell.camera, cell.X_WC, cell_shapes(cell, wall_h) + parts)
        t0 = k * 10_000_000_000
        sets.append([model.apply(depth, t0 + i * 33_333_333) for i in range(n_avg)])
    return cell, sets


def emulator_frame_sets(kinds: list[str], seeds: list[int], n_avg: int) -> tuple[CellModel, list[list[np.ndarray]], list[str]]:
    """(cell as told, frame sets, labels): the first n_avg Kinect frames of each emulator scenario."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from binpick.cell.cell import load_cell
    from sim.scenarios import build

    cell = CellModel.from_description(load_cell())
    sets, labels = [], []
    for kind in kinds:
        for seed in seeds:
            emu = build(kind, seed)
            frames = []
            out = emu.last_output
            if out.depth is not None:
                frames.append(out.depth.depth_mm.copy())
            while len(frames) < n_avg:
                out = emu.step(None)
                if out.depth is not None:
                    frames.append(out.depth.depth_mm.copy())
            emu.close()
            sets.append(frames)
            labels.append(f"{kind}/{seed}")
    return cell, sets, labels


HARD_FRAMES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "vision_hard_frames.mcap"


def hard_frame_sets(path: str | Path = HARD_FRAMES) -> tuple[CellModel, list[list[np.ndarray]], list[str], list[dict]]:
    """(cell as told, frame sets, labels, per set the request's exclusions and seed) of the hard frames."""
    from binpick.cell.cell import load_cell
    from services.vision.recorded import recorded_requests

    recs = recorded_requests(path)
    sets = [[f.depth_mm for f in r.frames] for r in recs]
    labels = [f"{r.label} (seed {r.seed}, {r.result.reason or 'pose'})" for r in recs]
    extra = [{"seed": r.seed, "exclude_p_W": r.exclude_p_W, "exclude_radius_m": r.exclude_radius_m} for r in recs]
    return CellModel.from_description(load_cell()), sets, labels, extra


# -- the measurement --------------------------------------------------------------------------
def bench_frames(
    frames: list[np.ndarray],
    camera: PinholeCamera,
    X_WC: np.ndarray,
    bin_geometry: BinGeometry,
    markers_W: np.ndarray | None = None,
    gripper: GripperGeometry | None = None,
    params: VisionParams | None = None,
    n_avg: int = 3,
    repeats: int = 5,
) -> dict:
    """Time Algorithm 1 on consecutive groups of n_avg uint16 depth frames (e.g. from the emulator); params: default the service's."""
    cell = CellModel(camera, X_WC, bin_geometry, markers_W)
    sets = [frames[i : i + n_avg] for i in range(0, len(frames) - n_avg + 1, n_avg)]
    return bench_frame_sets(cell, sets, gripper or load_gripper(), params or service_params(), repeats)


def bench_frame_sets(cell: CellModel, sets: list[list[np.ndarray]], gripper: GripperGeometry, params: VisionParams, repeats: int,
                     requests: list[dict] | None = None) -> dict:
    """requests: per frame set, the request's "exclude_p_W" and "exclude_radius_m" and the engine's
    RANSAC "seed" (default: none excluded, params.seed)."""
    cv2.setNumThreads(1)
    requests = requests or [{} for _ in sets]
    estimators: dict[int, GripperPoseEstimator] = {}

    def run(i: int):
        seed = requests[i].get("seed", params.seed)
        if seed not in estimators:
            estimators[seed] = GripperPoseEstimator(cell, gripper, replace(params, seed=seed))
        return estimators[seed].compute(sets[i], requests[i].get("exclude_p_W"), requests[i].get("exclude_radius_m", 0.0))

    for i in range(min(2, len(sets))):  # warm-up (kernel cache, first-call costs)
        run(i)
    rows = []
    statuses: dict[str, int] = {}
    best: dict[str, list[float]] = {"pose_ms": [], "total_ms": []}
    for i in range(len(sets)):
        per_set = []
        for _ in range(repeats):
            c0 = time.thread_time()
            r = run(i)
            cpu_ms = 1e3 * (time.thread_time() - c0)
            t = r.timings_s
            cm = t.get("preprocess", 0.0) + t.get("correlation", 0.0) + t.get("maxima", 0.0)
            ev = t.get("evaluation", 0.0)
            rows.append(
                {
                    "correlation_and_maxima_ms": 1e3 * cm,
                    "evaluation_ms": 1e3 * ev,
                    "pose_ms": 1e3 * (cm + ev),
                    "average_ms": 1e3 * t.get("average", 0.0),
                    "calibration_ms": 1e3 * t.get("calibration", 0.0),
                    "total_ms": 1e3 * t["total"],
                    "correlation_only_ms": 1e3 * t.get("correlation", 0.0),
                    "total_cpu_ms": cpu_ms,
                    "hypotheses": len(r.hypotheses),
                }
            )
            per_set.append(rows[-1])
        best["pose_ms"].append(min(row["pose_ms"] for row in per_set))
        best["total_ms"].append(min(row["total_ms"] for row in per_set))
        statuses[r.status.value] = statuses.get(r.status.value, 0) + 1
    out = {k: _stats([row[k] for row in rows]) for k in rows[0]}
    # other processes share the cores: the best of the repeats of each frame set is the time without
    # them; thread CPU time is what the computation itself costs
    out["pose_ms_best_of_repeats"] = _stats(best["pose_ms"])
    out["total_ms_best_of_repeats"] = _stats(best["total_ms"])
    out["statuses_per_frame_set"] = statuses
    out["bare_correlation"] = _bare_correlation(cell, gripper, params, sets[0])
    return out


def _bare_correlation(cell: CellModel, gripper: GripperGeometry, params: VisionParams, frames: list[np.ndarray], n: int = 50) -> dict:
    """cv2.filter2D alone, with the kernel the pipeline uses for these frames (its M_d): at search
    resolution (as the pipeline runs it) and at full resolution (OpenCV's DFT path)."""
    cam = cell.camera
    f = params.search_factor
    res0 = GripperPoseEstimator(cell, gripper, params).compute(frames)
    m_d = res0.closest_depth_m
    s = cam.pixel_scale_m(m_d)
    g, h0 = cell.height_gain(1)
    depth = frames[0].astype(np.float32) / 1000.0
    height = np.where(frames[0] > 0, np.float32(h0) + depth * g, 0.0).astype(np.float32)
    low = cv2.resize(height, (cam.width // f, cam.height // f), interpolation=cv2.INTER_AREA)
    k_low = build_kernel(gripper, params.grasp, s * f)
    k_full = build_kernel(gripper, params.grasp, s)
    res = {"closest_depth_m": m_d}
    for name, img, k in (("search_resolution", low, k_low), ("full_resolution", height, k_full)):
        cv2.filter2D(img, cv2.CV_32F, k)
        ts = []
        for _ in range(n):
            t0 = time.perf_counter()
            cv2.filter2D(img, cv2.CV_32F, k, borderType=cv2.BORDER_REPLICATE)
            ts.append(1e3 * (time.perf_counter() - t0))
        res[name] = {"image": list(img.shape), "kernel": list(k.shape), "ms": _stats(ts)}
    return res


SOURCES = ("emulator", "hard", "synthetic")
_LINES = (
    ("correlation_and_maxima_ms", "correlation + maxima"),
    ("evaluation_ms", "evaluation"),
    ("pose_ms", "pose (paper's figure)"),
    ("average_ms", "n-frame averaging"),
    ("calibration_ms", "marker calibration"),
    ("total_ms", "total"),
    ("correlation_only_ms", "correlation alone (in pipeline)"),
    ("total_cpu_ms", "total, thread CPU time"),
    ("pose_ms_best_of_repeats", "pose, best of repeats per frame set"),
    ("total_ms_best_of_repeats", "total, best of repeats per frame set"),
)


def _print(name: str, source: str, f: dict, search_factor: int, load: float) -> None:
    print(f"vision bench [{name}] ({source}, search 1/{search_factor}, load {load:.2f})")
    for key, label in _LINES:
        print(f"  {label:36s} median {f[key]['median']:7.3f} ms   p99 {f[key]['p99']:7.3f} ms   max {f[key]['max']:7.3f} ms")
    print(f"  {'hypotheses evaluated per pose':36s} median {f['hypotheses']['median']:7.1f}      p99 {f['hypotheses']['p99']:7.1f}      max {f['hypotheses']['max']:5.0f}")
    for bname, b in f["bare_correlation"].items():
        if isinstance(b, dict):
            print(f"  bare filter2D {bname:22s} {b['image']} * {b['kernel']}: median {b['ms']['median']:.3f} ms  p99 {b['ms']['p99']:.3f} ms")
    print(f"  statuses per frame set: {f['statuses_per_frame_set']}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench vision", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--source", default="emulator,hard",
                        help=f"comma-separated frame sources, of {', '.join(SOURCES)} (default: %(default)s)")
    parser.add_argument("--seeds", type=int, default=3, help="emulator: seeds per Fig. 8 pile type (default 3)")
    parser.add_argument("--hard-frames", type=Path, default=HARD_FRAMES, help="hard: the recording (default: the test fixture)")
    parser.add_argument("--piles", type=int, default=30, help="number of synthetic piles (default 30)")
    parser.add_argument("--parts", type=int, default=25, help="parts per synthetic pile (default 25)")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per frame set (default 5)")
    parser.add_argument("--n-avg", type=int, default=3, help="frames averaged per pose, emulator and synthetic (default 3)")
    parser.add_argument("--grasp", choices=["outer", "inner"], default="outer")
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic piles")
    parser.add_argument("--out", default="out/bench_vision.json", help="JSON file for the figures (default out/bench_vision.json)")
    args = parser.parse_args(argv)
    sources = [x.strip() for x in args.source.split(",") if x.strip()]
    bad = [x for x in sources if x not in SOURCES]
    if bad or not sources:
        parser.error(f"unknown source(s) {bad}; choose from {', '.join(SOURCES)}")

    cv2.setNumThreads(1)
    params = service_params(GraspType(args.grasp))
    gripper = load_gripper()
    report = {
        "benchmark": "vision",
        "grasp": args.grasp,
        "params": {"max_valid_poses": params.max_valid_poses, "search_factor": params.search_factor, "angle_search_deg": params.angle_search_deg},
        "threads": {"cv2": cv2.getNumThreads(), "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS")},
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]},
        "paper_ms": {"correlation_and_maxima": 10.0, "evaluation": 8.0, "pose": 18.0},
        "sources": {},
    }
    for name in sources:
        t0 = time.perf_counter()
        extra = None
        if name == "synthetic":
            cell, sets = synthetic_frame_sets(args.piles, args.parts, args.n_avg, args.seed)
            source = f"synthetic piles: {args.piles} x {args.parts} parts, Kinect v1 model, {args.n_avg} frames averaged, seed {args.seed}"
            labels = [f"pile {k}" for k in range(len(sets))]
        elif name == "emulator":
            kinds = ["identical_metal", "mixed_metal", "toys", "all_mixed"]
            cell, sets, labels = emulator_frame_sets(kinds, list(range(1, args.seeds + 1)), args.n_avg)
            source = f"emulator Fig. 8 piles {kinds}, seeds 1..{args.seeds}, {args.n_avg} frames averaged"
        else:
            cell, sets, labels, extra = hard_frame_sets(args.hard_frames)
            source = f"{args.hard_frames.name}: {len(sets)} frame sets of a lockstep run (late in the pile, no pose), as requested"
        t_gen = time.perf_counter() - t0
        figures = bench_frame_sets(cell, sets, gripper, params, args.repeats, extra)
        report["sources"][name] = {"source": source, "frame_sets": labels, "frame_generation_s": t_gen, "figures": figures}
        _print(name, source, figures, params.search_factor, os.getloadavg()[0])
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2))
    print(f"max_valid_poses {params.max_valid_poses} (the service's); wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
