"""Depth frames of the Fig. 8 pile types as PNG images: ``python -m sim.figures [--out docs]``.

Each image is the first Kinect frame (16UC1 mm through the noise model) of the scenario with seed 1,
colour-mapped by height above the bin floor (0 to 0.15 m); invalid pixels (0) are black.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from sim.scenarios import build  # noqa: E402

FIG8 = {"a": "identical_metal", "b": "mixed_metal", "c": "toys", "d": "all_mixed"}


def depth_png(depth_mm: np.ndarray, floor_mm: float, span_mm: float = 150.0) -> np.ndarray:
    """BGR image of a depth frame: viridis over height above the floor, black where invalid."""
    h = np.clip((floor_mm - depth_mm.astype(float)) / span_mm, 0.0, 1.0)
    img = cv2.applyColorMap((h * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
    img[depth_mm == 0] = 0
    return img


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for letter, kind in FIG8.items():
        e = build(kind, a.seed)
        o = e.last_output
        floor_mm = 1000.0 * (e.cell.X_WC[2, 3] - e.cell.bin.floor_centre_W[2])
        path = out / f"depth_fig8{letter}_{kind}.png"
        cv2.imwrite(str(path), depth_png(o.depth.depth_mm, floor_mm))
        print(path, f"{len(e.parts)} parts")
        e.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
