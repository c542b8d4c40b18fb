"""What the confusers cost: generating ``hard`` scenes against ``paper`` scenes, interleaved.

Each repeat generates the first ``scans`` scenes of both presets (in memory, no writing), one
scene of ``paper`` then the same-index scene of ``hard``, in one process and thread, after one
untimed pass that builds the tree, airframe and bird pools. Reported: scans per second of each and
the ratio hard / paper of the time per scan, min / median / max over repeats.

Run: ``python -m skyscan.bench.hard_perf [--scans 100] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from ..generators.presets import resolve
from ..generators.sequence import generate_frames


def _scene_times(presets: tuple[str, ...], scans: int) -> dict[str, float]:
    groups = {p: resolve(p)[0].groups[0] for p in presets}
    spent = dict.fromkeys(presets, 0.0)
    for i in range(scans):
        for p in presets:  # interleaved scene by scene
            t0 = time.perf_counter()
            for _ in generate_frames(groups[p], np.random.SeedSequence([7, i])):
                pass
            spent[p] += time.perf_counter() - t0
    return spent


def hard_perf(scans: int = 100, repeat: int = 5) -> dict:
    presets = ("paper", "hard")
    _scene_times(presets, scans)  # warm-up: pools and BVHs
    runs = [_scene_times(presets, scans) for _ in range(repeat)]
    ratio = np.array([r["hard"] / r["paper"] for r in runs])
    rate = {p: [scans / r[p] for r in runs] for p in presets}
    return {"scans": scans, "repeat": repeat,
            "scans_per_s": {p: [round(min(v), 1), round(float(np.median(v)), 1), round(max(v), 1)]
                            for p, v in rate.items()},
            "time_ratio_hard_over_paper": [round(float(ratio.min()), 2), round(float(np.median(ratio)), 2),
                                           round(float(ratio.max()), 2)]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skyscan.bench.hard_perf", description=__doc__.split("\n")[0])
    ap.add_argument("--scans", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    r = hard_perf(args.scans, args.repeat)
    for p, (lo, med, hi) in r["scans_per_s"].items():
        print(f"{p:<6} {med:7.1f} scans/s (min {lo}, max {hi})")
    lo, med, hi = r["time_ratio_hard_over_paper"]
    print(f"time per scan, hard / paper: {med} (min {lo}, max {hi}) over {r['repeat']} repeats of "
          f"{r['scans']} scans")
    return 0


if __name__ == "__main__":
    sys.exit(main())
