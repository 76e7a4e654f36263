"""Shared by the per-call benchmarks (kinematics, estimation): time calls, print a table, write JSON."""
from __future__ import annotations

import json
import os
import platform
import time

import numpy as np


def time_calls(fn, args_list) -> dict[str, float]:
    """Time fn(*args) once per entry (after a warm-up pass over the first 100), in microseconds."""
    for args in args_list[:100]:
        fn(*args)
    out = np.empty(len(args_list))
    for i, args in enumerate(args_list):
        t0 = time.perf_counter_ns()
        fn(*args)
        out[i] = time.perf_counter_ns() - t0
    us = out / 1e3
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max()), "calls": len(args_list)}


def report(benchmark: str, seed: int, results: dict[str, dict], out_path: str, label: str = "call") -> int:
    """Print the per-call table and write it with the machine facts to ``out_path``."""
    data = {"benchmark": benchmark, "seed": seed,
            "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(), "load_average_1min": os.getloadavg()[0]},
            "results": results}
    width = max(map(len, results))
    print(f"{label:<{width}}  median_us  p99_us  max_us")
    for name, r in results.items():
        print(f"{name:<{width}}  {r['median_us']:9.1f}  {r['p99_us']:6.1f}  {r['max_us']:6.0f}")
    out_dir = os.path.dirname(out_path)
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
    with open(out_path, "w") as f:
        json.dump(data, f, indent=2)
    print(f"written to {out_path}")
    return 0
