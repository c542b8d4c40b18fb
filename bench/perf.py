"""``skyscan perf``: speed benchmarks, each reported as a ratio to a reference run alongside.

``generate``
    Scans per second of the full generator (meshes, layout, casting, noise, labels, MCAP writing)
    against a bare Embree cast of the same rays against the same scenes, both on one core.
``io``
    Frames and MB per second reading a dataset through skyscan against raw ``mcap`` iteration of
    the same files, plus file size per frame.
``segment``
    RBNN against scikit-learn's ``DBSCAN(eps=r, min_samples=1)`` on the same frames, interleaved
    frame by frame, one thread each, partitions checked identical: ``paper`` frames and full
    HDL-64E frames with ground (at 5 Hz, 0.0864° steps: > 100 k points).
``pipeline``
    Frames per second end to end (segment, describe, classify, track) of each tracking pipeline,
    p50 / p95 per frame and per stage, and the real-time factor against the sensor's 10 Hz; the
    detection-only ``rbnn-voxnet`` runs interleaved with them, frame by frame, as the reference.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from skyscan.errors import NotAvailableError


def _times(fn, repeat: int) -> list[float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def _best(fn, repeat: int) -> float:
    return min(_times(fn, repeat))


def perf_generate(scans: int = 300, repeat: int = 3, preset: str = "paper") -> dict:
    """Full generator vs bare Embree on the first ``scans`` scenes of ``preset``.

    The generator's time includes building the tree and drone pools' meshes and BVHs as the scans
    need them (after the first scan, which warms the caches of both sides); over a whole dataset
    that cost is spread thinner than over a few hundred scans.
    """
    from embreex import rtcore, rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    from skyscan.config import dump_yaml
    from ..generators.dataset import GENERATOR_NAME, SequenceJob, write_job
    from ..generators.presets import resolve
    from ..generators.scenarios import build_objects
    from ..generators.sensors import sensor_model, sweep_rays
    from ..generators.sequence import mount_pose
    from skyscan.frame import SequenceInfo
    from skyscan.version import FORMAT_VERSION

    cfg, _ = resolve(preset)
    group = cfg.groups[0]
    seeds = np.random.SeedSequence(cfg.seed).spawn(scans)
    config_yaml = dump_yaml(cfg)
    rays = sweep_rays(sensor_model(group.sensor.model), group.sensor.rotation_hz)
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [SequenceJob(f"s{i:05d}", group, seed, Path(tmp) / f"s{i:05d}.mcap",
                            SequenceInfo(f"s{i:05d}", FORMAT_VERSION, "perf", GENERATOR_NAME, preset, i, "-",
                                         group.sensor.model), config_yaml)
                for i, seed in enumerate(seeds)]
        write_job(jobs[0])  # warm the per-sensor caches (ray directions, mesh templates)
        gen_times = _times(lambda: [write_job(j) for j in jobs], max(repeat, 2))
        t_cold, t_gen = gen_times[0], min(gen_times[1:])
        mb = sum(j.path.stat().st_size for j in jobs) / 1e6

    # the bare reference: the same scenes' triangles in one Embree scene, one full cast per sweep
    pose = mount_pose(group)
    dirs = np.ascontiguousarray(rays.directions @ pose[:3, :3].T.astype(np.float32))
    origins = np.ascontiguousarray(np.broadcast_to(pose[:3, 3].astype(np.float32), dirs.shape))
    # each scene is built (untimed) and then cast at once, as the generator does, so that both
    # cast against a BVH that is fresh in the cache; the best of `repeat` casts counts
    device = rtcore.EmbreeDevice()  # one device for all (embreex makes one per scene otherwise)
    dists = np.full(len(dirs), 121.0, np.float32)
    t_bare = 0.0
    for seed in seeds:
        objs = build_objects(np.random.default_rng(seed), group, 0.1, np.array([0.0, 0.1]))
        scene = rtcore_scene.EmbreeScene(device)
        tri = np.concatenate([o.world_vertices(0.0)[o.mesh.faces] for o in objs]).astype(np.float32)
        TriangleMesh(scene, tri)
        scene.run(origins[:1], dirs[:1])  # commit: build the BVH outside the timing
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            scene.run(origins, dirs, dists=dists.copy(), output=1)
            best = min(best, time.perf_counter() - t0)
        t_bare += best
    n_rays = len(dirs)
    return {
        "preset": preset, "scans": scans, "rays_per_scan": n_rays,
        "generator_scans_per_s": scans / t_gen, "bare_embree_scans_per_s": scans / t_bare,
        "generator_cold_scans_per_s": scans / t_cold,
        "generator_mrays_per_s": scans * n_rays / t_gen / 1e6,
        "bare_embree_mrays_per_s": scans * n_rays / t_bare / 1e6,
        "ratio": t_bare / t_gen, "ratio_cold": t_bare / t_cold, "mcap_mb_written": mb,
    }


def perf_io(dataset: Path | None = None, repeat: int = 3) -> dict:
    """Reading through skyscan vs raw mcap iteration of the same files."""
    from mcap.reader import make_reader

    from skyscan.format import Dataset

    tmp = None
    if dataset is None:
        from ..generators.dataset import generate_dataset
        from ..generators.presets import resolve

        tmp = tempfile.TemporaryDirectory()
        dataset = Path(tmp.name) / "quick"
        cfg, preset = resolve("quick")
        print(f"perf io: generating the quick preset into {dataset} ...", file=sys.stderr)
        generate_dataset(cfg, dataset, preset=preset)
    ds = Dataset(dataset)
    paths = [ds.path_of(s) for s in ds.sequence_ids]
    size = sum(p.stat().st_size for p in paths)

    def raw():
        n = 0
        for p in paths:
            with open(p, "rb") as f:
                for _, _, m in make_reader(f).iter_messages():
                    n += len(m.data)
        return n

    def ours():
        frames = points = 0
        for sid in ds.sequence_ids:
            for fr in ds.frames(sid):
                frames += 1
                points += len(fr.points)
        return frames, points

    payload = raw()
    frames, points = ours()
    t_raw = _best(raw, repeat)
    t_ours = _best(ours, repeat)
    out = {
        "dataset": str(dataset), "sequences": len(paths), "frames": frames, "points": points,
        "file_mb": size / 1e6, "payload_mb": payload / 1e6, "compression": "zstd chunks (4 MiB)",
        "bytes_per_frame": size / frames, "bytes_per_point": size / max(points, 1),
        "raw_mcap_frames_per_s": frames / t_raw, "skyscan_frames_per_s": frames / t_ours,
        "raw_mcap_mb_per_s": size / 1e6 / t_raw, "skyscan_mb_per_s": size / 1e6 / t_ours,
        "ratio": t_raw / t_ours,
    }
    if tmp is not None:
        tmp.cleanup()
    return out


PIPELINES = ("rbnn-voxnet-kf", "rbnn-voxnet-corr", "rbnn-voxnet-ukf", "rbnn-voxnet-imm")


def perf_pipeline(dataset: Path, detector: Path, frames: int | None = None, repeat: int = 3,
                  sensor_hz: float = 10.0) -> dict:
    """Per-frame wall time of each tracking pipeline and the detection-only reference.

    The frames are read into memory first (reading is not timed); each repeat runs every sequence
    through every method, the methods taking turns frame by frame, so that all see the same load.
    """
    from skyscan.format import Dataset
    from skyscan.registry import methods as registry

    from ..methods.pipelines import RbnnVoxNet

    ds = Dataset(dataset)
    seqs, n = [], 0
    for sid in ds.sequence_ids:
        fr = list(ds.frames(sid))
        if frames is not None:
            fr = fr[:max(0, frames - n)]
        if fr:
            seqs.append(fr)
            n += len(fr)
    if not n:
        raise NotAvailableError(f"perf pipeline: {dataset} has no frames")
    names = ("rbnn-voxnet",) + PIPELINES
    made = {"rbnn-voxnet": RbnnVoxNet.from_checkpoint(detector)}
    for name in PIPELINES:
        made[name] = registry.create(name, detector_checkpoint=str(detector)).fit([])
    per_repeat = {k: [] for k in names}
    frame_s = {k: [] for k in names}
    stage_s = {k: {} for k in names}
    for _ in range(repeat):
        totals = dict.fromkeys(names, 0.0)
        for seq in seqs:
            for m in made.values():
                m.reset()
            for frame in seq:
                for name in names:
                    t0 = time.perf_counter()
                    res = made[name].step(frame)
                    dt = time.perf_counter() - t0
                    totals[name] += dt
                    frame_s[name].append(dt)
                    for stage, v in res.timings.items():
                        stage_s[name].setdefault(stage, []).append(v)
        for name in names:
            per_repeat[name].append(n / totals[name])
    out = {"dataset": str(dataset), "frames": n, "repeat": repeat, "sensor_hz": sensor_hz,
           "torch_threads": int(__import__("torch").get_num_threads()), "methods": {}}
    ref_fps = float(np.median(per_repeat["rbnn-voxnet"]))
    for name in names:
        fps = np.array(per_repeat[name])
        t = np.array(frame_s[name])
        out["methods"][name] = {
            "fps_min": float(fps.min()), "fps_median": float(np.median(fps)), "fps_max": float(fps.max()),
            "frame_ms_p50": float(np.percentile(t, 50) * 1e3), "frame_ms_p95": float(np.percentile(t, 95) * 1e3),
            "realtime_factor": float(np.median(fps) / sensor_hz),
            "fps_vs_detection_only": float(np.median(fps) / ref_fps),
            "stage_ms_p50": {k: float(np.percentile(v, 50) * 1e3) for k, v in stage_s[name].items()},
            "stage_ms_p95": {k: float(np.percentile(v, 95) * 1e3) for k, v in stage_s[name].items()},
        }
    return out


def _print_pipeline(res: dict) -> None:
    print(f"perf pipeline ({res['frames']} frames x {res['repeat']} repeats, torch threads "
          f"{res['torch_threads']}; real-time factor = fps / {res['sensor_hz']:g} Hz;\n"
          "  target for rbnn-voxnet-kf: >= 20x real time, p95 < 100 ms)")
    print(f"  {'method':<18}{'fps min/med/max':>22}{'p50 ms':>9}{'p95 ms':>9}{'x real':>8}{'vs det':>8}"
          "   stage p50 ms")
    for name, r in res["methods"].items():
        stages = " ".join(f"{k}={v:.2f}" for k, v in r["stage_ms_p50"].items())
        fps = f"{r['fps_min']:.1f}/{r['fps_median']:.1f}/{r['fps_max']:.1f}"
        print(f"  {name:<18}{fps:>22}{r['frame_ms_p50']:>9.2f}{r['frame_ms_p95']:>9.2f}"
              f"{r['realtime_factor']:>8.1f}{r['fps_vs_detection_only']:>8.2f}   {stages}")


def _segment_frames(preset: str, ground: bool, count: int, seed: int) -> list:
    import dataclasses

    from ..generators.presets import resolve
    from ..generators.sequence import generate_frames

    group = resolve(preset)[0].groups[0]
    if ground:
        group = dataclasses.replace(group, scene=dataclasses.replace(group.scene, ground=True),
                                    sensor=dataclasses.replace(group.sensor, rotation_hz=5.0))
    seeds = np.random.SeedSequence(seed).spawn(count)
    return [next(generate_frames(group, s)).points.xyz for s in seeds]


def perf_segment(scans: int = 20, repeat: int = 3, radius: float | None = None, min_size: int | None = None,
                 preset: str = "paper") -> dict:
    """RBNN vs DBSCAN, interleaved per frame, one thread each; min / median / max of the ratio."""
    from sklearn.cluster import DBSCAN
    from threadpoolctl import threadpool_limits

    from ..methods.pipelines import DEFAULT_MIN_SIZE, DEFAULT_RADIUS_M
    from ..methods.rbnn import rbnn, relabel

    r = DEFAULT_RADIUS_M if radius is None else radius
    k = DEFAULT_MIN_SIZE if min_size is None else min_size
    out: dict = {"radius_m": r, "min_size": k, "repeat": repeat}
    for name, ground, n in (("paper", False, scans), ("hdl64e_ground_5hz", True, max(2, scans // 10))):
        frames = _segment_frames(preset, ground, n, seed=2024)
        t_ours, t_ref, identical = [], [], True
        with threadpool_limits(1):
            for xyz in frames:
                best_ours = best_ref = np.inf
                for _ in range(repeat):  # interleaved: ours, then the reference, same frame
                    t0 = time.perf_counter()
                    ours = rbnn(xyz, r, k)
                    t1 = time.perf_counter()
                    ref = DBSCAN(eps=r, min_samples=1).fit(xyz).labels_
                    t2 = time.perf_counter()
                    best_ours, best_ref = min(best_ours, t1 - t0), min(best_ref, t2 - t1)
                identical &= bool(np.array_equal(ours, relabel(ref, k)))
                t_ours.append(best_ours)
                t_ref.append(best_ref)
        ratio = np.array(t_ref) / np.array(t_ours)
        pts = np.array([len(x) for x in frames])
        out[name] = {"frames": n, "points_median": int(np.median(pts)), "points_max": int(pts.max()),
                     "rbnn_ms_median": 1e3 * float(np.median(t_ours)), "dbscan_ms_median": 1e3 * float(np.median(t_ref)),
                     "ratio_min": float(ratio.min()), "ratio_median": float(np.median(ratio)),
                     "ratio_max": float(ratio.max()), "identical_partitions": identical}
    out["load_average"] = list(os.getloadavg())
    return out


def _print(title: str, rows: dict) -> None:
    print(title)
    for k, v in rows.items():
        print(f"  {k:<26} {v:.4g}" if isinstance(v, float) else f"  {k:<26} {v}")


def run_perf(args: argparse.Namespace) -> int:
    if args.what == "generate":
        res = perf_generate(scans=args.scans or 300, repeat=args.repeat)
        _print("perf generate (one core; ratio = generator rate / bare Embree rate, target >= 0.5;\n"
               "  cold = the first pass, which also builds the tree and drone pools)", res)
    elif args.what == "io":
        res = perf_io(args.dataset, repeat=args.repeat)
        _print("perf io (ratio = skyscan rate / raw mcap rate, target >= 0.8)", res)
    elif args.what == "segment":
        res = perf_segment(scans=args.scans or 20, repeat=args.repeat)
        _print("perf segment (one thread each, interleaved; ratio = DBSCAN time / RBNN time, target >= 20)", res)
    elif args.what == "pipeline":
        if args.dataset is None or args.detector is None:
            raise NotAvailableError("perf pipeline needs --dataset DIR (e.g. a canopy-pass dataset) and "
                                    "--detector CHECKPOINT (from skyscan track --train)")
        res = perf_pipeline(args.dataset, args.detector, frames=args.scans, repeat=args.repeat)
        _print_pipeline(res)
    else:
        raise NotAvailableError(f"'skyscan perf {args.what}' is not available yet")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0
