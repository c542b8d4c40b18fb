"""Points per frame and drone points versus range for a sensor (the README's tables).

    python -m skyscan.bench.sensor_table [--sensor hdl64e] [--trials 20]
    python -m skyscan.bench.sensor_table --beam [--trials 20]

A drone of each span hovers level with the sensor (3 m mount, the paper preset's) at each range,
with a random azimuth and yaw, and the mean number of its returns and the share of placements with
at least 5 (enough for a cluster) are printed. ``--beam`` prints the effect of the beam instead: a
0.6 m drone against the sky or in front of a building, in the drone material or the dark one, with
a bare ray per firing, a 2 mrad footprint of 8 sub-rays, and that footprint with dual returns.
Seeded: the same command gives the same table.
"""

from __future__ import annotations

import argparse

import numpy as np

from skyscan.config import from_dict
from ..generators.config import GroupConfig, SceneConfig
from ..generators.catalogue import random_drone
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


#: (label, beam config) of the beam-effect table's columns.
BEAMS = (("bare ray", {}), ("2 mrad x 8", {"divergence_mrad": 2.0, "subrays": 8}),
         ("2 mrad x 8, dual", {"divergence_mrad": 2.0, "subrays": 8, "returns": "dual"}))


def beam_effect(sensor: str, trials: int, span_m: float = 0.6, height_m: float = 3.0) -> dict:
    """(background, material, beam label, range) -> (mean drone points, share >= 5, mean last returns).

    Every beam sees the same placements (drone, azimuth, yaw) and noise seeds.
    """
    from ..generators.catalogue import darkened
    from ..generators.meshes import primitive

    rng = np.random.default_rng(2024)
    cfg = SceneConfig(drone_span_m=(span_m, span_m))
    out = {}
    for r in RANGES_M:
        placements = [(random_drone(rng, cfg), rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi))
                      for _ in range(trials)]
        for background in ("sky", "wall"):
            for material in ("drone", "dark"):
                for label, beam in BEAMS:
                    g = from_dict(GroupConfig, {"name": "t", "background": False, "sensor": {
                        "model": sensor, "mount": {"height_m": height_m}, "beam": beam}})
                    counts, last = [], []
                    for k, (body, az, yaw) in enumerate(placements):
                        mesh = darkened(body.mesh, np.random.default_rng(k)) if material == "dark" else body.mesh
                        u = np.array([np.cos(az), np.sin(az)])
                        objs = [SceneObject(1, mesh, static((*(r * u), height_m), yaw), body.scale)]
                        if background == "wall":
                            wall = primitive(np.random.default_rng(k), "cube", 8.0)
                            objs.append(SceneObject(2, wall, static((*((r + 3.0 + 4.0) * u), 0.0), az)))
                        (frame,) = generate_frames(g, np.random.SeedSequence([r, k]), objects=objs)
                        mine = frame.points.instance == 1
                        counts.append(int(mine.sum()))
                        last.append(int((mine & (frame.points.return_id == 1)).sum()))
                    c = np.array(counts)
                    out[(background, material, label, r)] = (float(c.mean()), float((c >= 5).mean()),
                                                             float(np.mean(last)))
    return out


def print_beam_effect(sensor: str, trials: int) -> None:
    table = beam_effect(sensor, trials)
    print(f"drone returns versus range, {sensor}, a 0.6 m drone level with the sensor, {trials} "
          f"placements each: mean points (share with >= 5; in dual mode, mean of them that are a\n"
          f"second return, return = 1)\n")
    for background in ("sky", "wall"):
        for material in ("drone", "dark"):
            print(f"\n{material} material ({'0.05-0.35' if material == 'drone' else '0.02-0.05'} albedo), "
                  + ("against the sky" if background == "sky" else "in front of a building") + "\n")
            print("| range (m) | " + " | ".join(label for label, _ in BEAMS) + " |")
            print("|---:|" + "---:|" * len(BEAMS))
            for r in RANGES_M:
                cells = []
                for label, _ in BEAMS:
                    mean, share, last = table[(background, material, label, r)]
                    cells.append(f"{mean:.1f} ({share:.0%}" + (f"; {last:.1f})" if "dual" in label else ")"))
                print(f"| {r} | " + " | ".join(cells) + " |")


def points_per_frame(preset: str, scenes: int) -> np.ndarray:
    cfg, _ = resolve(preset)
    seeds = np.random.SeedSequence(cfg.seed).spawn(scenes)
    return np.array([len(next(generate_frames(cfg.groups[0], s)).points) for s in seeds])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sensor", default="hdl64e")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--scenes", type=int, default=200, help="paper scenes for points per frame")
    ap.add_argument("--beam", action="store_true", help="the beam-effect table instead")
    args = ap.parse_args(argv)
    if args.beam:
        print_beam_effect(args.sensor, args.trials)
        return 0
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
