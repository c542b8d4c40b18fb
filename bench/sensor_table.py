"""Points per frame and drone points versus range for a sensor (the README's table).

    python -m skyscan.bench.sensor_table [--sensor hdl64e] [--trials 20]

A drone of each span hovers level with the sensor (3 m mount, the paper preset's) at each range,
with a random azimuth and yaw, and the mean number of its returns and the share of placements with
at least 5 (enough for a cluster) are printed. Seeded: the same command gives the same table.
"""

from __future__ import annotations

import argparse

import numpy as np

from skyscan.config import from_dict
from ..generators.config import GroupConfig, SceneConfig
from ..generators.layout import random_drone
from ..generators.presets import resolve
from ..generators.scene import SceneObject
from ..generators.sequence import generate_frames
from ..generators.trajectories import static

RANGES_M = (5, 10, 15, 20, 30, 40, 50, 60, 80, 100, 120)
SPANS_M = (0.3, 0.6, 1.2)


def drone_points_by_range(sensor: str, trials: int, height_m: float = 3.0) -> dict:
    g = from_dict(GroupConfig, {"name": "t", "background": False,
                                "sensor": {"model": sensor, "mount": {"height_m": height_m}}})
    rng = np.random.default_rng(12345)
    out = {}
    for span in SPANS_M:
        cfg = SceneConfig(drone_span_m=(span, span))
        for r in RANGES_M:
            counts = []
            for k in range(trials):
                body = random_drone(rng, cfg)
                az = rng.uniform(0, 2 * np.pi)
                obj = SceneObject(1, body.mesh, static((r * np.cos(az), r * np.sin(az), height_m),
                                                       rng.uniform(0, 2 * np.pi)), body.scale)
                (frame,) = generate_frames(g, np.random.SeedSequence([int(span * 10), r, k]), objects=[obj])
                counts.append(frame.objects[0].num_points)
            c = np.array(counts)
            out[(span, r)] = (float(c.mean()), float((c >= 5).mean()))
    return out


def points_per_frame(preset: str, scenes: int) -> np.ndarray:
    cfg, _ = resolve(preset)
    seeds = np.random.SeedSequence(cfg.seed).spawn(scenes)
    return np.array([len(next(generate_frames(cfg.groups[0], s)).points) for s in seeds])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sensor", default="hdl64e")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--scenes", type=int, default=200, help="paper scenes for points per frame")
    args = ap.parse_args(argv)
    ppf = points_per_frame("paper", args.scenes)
    print(f"points per frame, paper preset ({args.scenes} scenes): mean {ppf.mean():.0f}, "
          f"median {np.median(ppf):.0f}, 5-95 % {np.percentile(ppf, 5):.0f}-{np.percentile(ppf, 95):.0f}")
    table = drone_points_by_range(args.sensor, args.trials)
    print(f"\ndrone returns versus range, {args.sensor}, drone level with the sensor, "
          f"{args.trials} placements each: mean points (share with >= 5)\n")
    print("| range (m) | " + " | ".join(f"span {s} m" for s in SPANS_M) + " |")
    print("|---:|" + "---:|" * len(SPANS_M))
    for r in RANGES_M:
        cells = [f"{table[(s, r)][0]:.1f} ({table[(s, r)][1]:.0%})" for s in SPANS_M]
        print(f"| {r} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
