"""Why vision gave no pose: the reasons of its rejected hypotheses tallied over a recording's pose
results, and one result's depth frame drawn with its hypotheses, each marked by its reason.

``binpick rejects RUN.mcap [--plot OUT.png] [--result K]``. It reads only what the cell published
(``vision/result`` and ``sensors/kinect/depth``), no ground truth. A reason's numbers are left out
when reasons are grouped ("approach depth -8.0 mm <= epsilon_p" and "... 2.0 mm ..." are one kind).
"""
from __future__ import annotations

import argparse
import re
import sys
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from binpick import codec, keys
from binpick.msgs import convert
from binpick.msgs.v1 import vision_pb2
from services.recorder.samples import iter_samples

VALID = "valid"
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?")


def reason_kind(reason: str) -> str:
    """A hypothesis's reject reason with its numbers as N ("" -> "valid"), so that reasons of one
    kind group together."""
    return _NUMBER.sub("N", reason).strip() or VALID


def status_name(result: vision_pb2.GripperPoseResult) -> str:
    return vision_pb2.GripperPoseResult.Status.Name(result.status).lower().replace("_", " ")


@dataclass
class RejectTally:
    """Over a recording's pose results: how many of each status, and the kinds of reason of the
    hypotheses evaluated for the results without a pose (every hypothesis, valid ones included:
    ``valid`` counts those skipped for another reason, e.g. excluded after a failed grasp)."""

    results: int = 0
    by_status: Counter = field(default_factory=Counter)
    no_pose_reasons: Counter = field(default_factory=Counter)
    hypotheses_per_no_pose: list[int] = field(default_factory=list)

    def add(self, result: vision_pb2.GripperPoseResult) -> None:
        self.results += 1
        self.by_status[status_name(result)] += 1
        if result.status == vision_pb2.GripperPoseResult.NO_VALID_POSE:
            self.no_pose_reasons.update(reason_kind(h.reject_reason) for h in result.hypotheses)
            self.hypotheses_per_no_pose.append(len(result.hypotheses))

    def lines(self) -> list[str]:
        out = [f"{self.results} pose results: " + ", ".join(f"{n} {s}" for s, n in self.by_status.most_common())]
        total = sum(self.no_pose_reasons.values())
        if total:
            out.append(f"hypotheses of the {len(self.hypotheses_per_no_pose)} results without a pose: {total} "
                       f"(median {np.median(self.hypotheses_per_no_pose):.0f} a result), rejected because:")
            out += [f"  {100.0 * n / total:5.1f}%  {n:5d}  {kind}" for kind, n in self.no_pose_reasons.most_common()]
        return out


def tally(results: Iterable[vision_pb2.GripperPoseResult]) -> RejectTally:
    t = RejectTally()
    for r in results:
        t.add(r)
    return t


def pose_results(recording: Path) -> list[vision_pb2.GripperPoseResult]:
    """The recording's vision results in the order it received them."""
    suffix = "/" + keys.VISION_RESULT.suffix
    return [codec.decode(vision_pb2.GripperPoseResult, s.payload)
            for s in iter_samples(recording, key_filter=lambda k: k.endswith(suffix), include_malformed=False)]


def depth_frame_mm(recording: Path, stamp_ns: int) -> np.ndarray | None:
    """The depth image (mm, 0 = no reading) stamped ``stamp_ns``, or None when it was not recorded."""
    suffix = "/" + keys.KINECT_DEPTH.suffix
    for s in iter_samples(recording, key_filter=lambda k: k.endswith(suffix), include_malformed=False):
        if s.publish_time_ns != stamp_ns:
            continue
        img = codec.decode(keys.KINECT_DEPTH.msg_type, s.payload)
        if codec.stamp_ns(img) == stamp_ns:
            return convert.depth_mm(img)
    return None


def plot_result(depth_mm: np.ndarray, result: vision_pb2.GripperPoseResult, out: Path, margin_px: int = 60) -> None:
    """Draw ``depth_mm`` around the result's hypotheses, each marked with its number and coloured
    by the kind of its reason (the chosen pose a green ring), with a legend of the kinds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    depth = depth_mm.astype(float)
    depth[depth_mm == 0] = np.nan
    hyps = list(result.hypotheses)
    kinds = [reason_kind(h.reject_reason) for h in hyps]
    palette = plt.get_cmap("tab10")
    colour = {k: palette(i % 10) for i, (k, _) in enumerate(Counter(kinds).most_common())}
    fig, ax = plt.subplots(figsize=(9, 7))
    lo, hi = np.nanpercentile(depth, [2, 98]) if np.isfinite(depth).any() else (0.0, 1.0)
    im = ax.imshow(depth, cmap="viridis", vmin=lo, vmax=hi)
    fig.colorbar(im, ax=ax, label="depth, mm")
    for i, (h, k) in enumerate(zip(hyps, kinds)):
        ax.plot(h.u_px, h.v_px, "o", ms=7, mfc="none", mew=2, color=colour[k])
        ax.annotate(str(i), (h.u_px, h.v_px), xytext=(4, 4), textcoords="offset points", color="white", fontsize=8)
    if result.status == vision_pb2.GripperPoseResult.POSE and hyps:
        chosen = min(hyps, key=lambda h: np.hypot(h.X_WG.position.x - result.X_WG.position.x,
                                                  h.X_WG.position.y - result.X_WG.position.y) if h.HasField("X_WG") else np.inf)
        ax.plot(chosen.u_px, chosen.v_px, "o", ms=16, mfc="none", mew=2.5, color="lime")
    if hyps:
        u = np.array([h.u_px for h in hyps])
        v = np.array([h.v_px for h in hyps])
        ax.set_xlim(max(u.min() - margin_px, 0), min(u.max() + margin_px, depth.shape[1]))
        ax.set_ylim(min(v.max() + margin_px, depth.shape[0]), max(v.min() - margin_px, 0))
    for k, c in colour.items():
        ax.plot([], [], "o", mfc="none", mew=2, color=c, label=f"{kinds.count(k)} x {k}")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.06), fontsize=8, frameon=False)
    ax.set_title(f"vision result at {result.header.stamp_ns * 1e-9:.3f} s: {status_name(result)}"
                 + (f" ({result.reason})" if result.reason else ""), fontsize=10)
    ax.set_xlabel("u, px")
    ax.set_ylabel("v, px")
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick rejects", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", type=Path, help="an MCAP recording of the cell (binpick demo's demo.mcap)")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw one result's depth frame and hypotheses to PNG")
    parser.add_argument("--result", type=int, default=-1, metavar="K",
                        help="which result without a pose to draw, 0 = the first, -1 = the last (default); "
                             "with no result without a pose, the K-th result")
    args = parser.parse_args(argv)
    if not args.recording.is_file():
        print(f"binpick rejects: {args.recording}: no such file", file=sys.stderr)
        return 1
    results = pose_results(args.recording)
    if not results:
        print(f"binpick rejects: {args.recording} holds no vision results ({keys.VISION_RESULT.suffix})", file=sys.stderr)
        return 1
    print("\n".join(tally(results).lines()))
    if args.plot is None:
        return 0
    pool = [r for r in results if r.status == vision_pb2.GripperPoseResult.NO_VALID_POSE] or results
    try:
        chosen = pool[args.result]
    except IndexError:
        print(f"binpick rejects: --result {args.result}: there are {len(pool)} to choose from", file=sys.stderr)
        return 1
    depth = depth_frame_mm(args.recording, chosen.header.stamp_ns)
    if depth is None:
        print(f"binpick rejects: the depth frame of the result at {chosen.header.stamp_ns * 1e-9:.3f} s is not in "
              f"the recording (record {keys.KINECT_DEPTH.suffix} to draw it)", file=sys.stderr)
        return 1
    plot_result(depth, chosen, args.plot)
    print(f"{args.plot}: the result at {chosen.header.stamp_ns * 1e-9:.3f} s, {len(chosen.hypotheses)} hypotheses")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
