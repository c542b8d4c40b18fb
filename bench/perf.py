"""``skyscan perf``: speed benchmarks, each reported as a ratio to a reference run alongside.

``generate``
    Scans per second of the full generator (meshes, layout, casting, noise, labels, MCAP writing)
    against a bare Embree cast of the same rays against the same scenes, both on one core.
``io``
    Frames and MB per second reading a dataset through skyscan against raw ``mcap`` iteration of
    the same files with the ``mcap`` reader's CRC checks on (skyscan checks every chunk's CRC too),
    plus file size per frame.
``memory``
    Peak RSS of generating (the largest worker) and of reading a growing part of a dataset, each
    in a fresh process (:mod:`.perf_memory`).
``segment``
    RBNN against scikit-learn's ``DBSCAN(eps=r, min_samples=1)`` on the same frames, interleaved
    frame by frame, one thread each, partitions checked identical: ``paper`` frames and full
    HDL-64E frames with ground (at 5 Hz, 0.0864° steps: > 100 k points).
``classify``
    Voxel descriptors + VoxNet inference in clusters per second, batched and one cluster at a time.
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

from skyscan.errors import ConfigError, NotAvailableError
from skyscan.format.atomic import write_text

from .checks import at_least, output_file


def _times(fn, repeat: int) -> list[float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def _best(fn, repeat: int) -> float:
    return min(_times(fn, repeat))


def spread(values) -> dict:
    """min / median / max of repeated measurements (every perf figure is reported so)."""
    v = np.asarray(values, float)
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max())}


def _timed(fn) -> tuple[float, float]:
    """(wall, CPU) seconds of ``fn()``; CPU counts every thread of this process."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def perf_generate(scans: int = 300, repeat: int = 3, preset: str = "paper", subrays: int = 0) -> dict:
    """Full generator vs a bare Embree cast of the same rays, interleaved scene by scene.

    For every scene (a one-sweep sequence of ``preset``'s first group, seeded as ``perf`` seeds it)
    and repetition, the generator writes the whole sequence file (``write_job``: objects, meshes,
    BVHs, casting, noise, labels, MCAP) and the bare side casts the sweep's rays once against an
    Embree scene of the same kind of scene's triangles (built outside its timing); which side goes
    first alternates, so outside load lands on both alike. Both run with one BLAS thread
    (threadpoolctl). The ratio of each (scene, repetition) is bare time / generator time; its
    min / median / max are reported, with the wall and CPU time per scan of each side (CPU / wall
    > 1 means a side used more than one core). ``subrays`` > 0 turns on a 2 mrad beam footprint of
    that many sub-rays; the bare side then casts all of them.
    """
    import dataclasses

    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh
    from threadpoolctl import threadpool_limits

    from skyscan.config import dump_yaml
    from skyscan.frame import SequenceInfo
    from skyscan.version import FORMAT_VERSION

    from ..generators.config import BeamConfig
    from ..generators.dataset import GENERATOR_NAME, SequenceJob, write_job
    from ..generators.presets import resolve
    from ..generators.raycast import embree_device
    from ..generators.sweep import SweepGeometry
    from ..generators.scenarios import build_objects
    from ..generators.sensors import sensor_model, sweep_rays
    from ..generators.sequence import mount_pose

    cfg, _ = resolve(preset)
    group = dataclasses.replace(cfg.groups[0], frames=1)
    if subrays > 0:
        beam = BeamConfig(divergence_mrad=2.0, subrays=subrays)
        group = dataclasses.replace(group, sensor=dataclasses.replace(group.sensor, beam=beam))
    seeds = np.random.SeedSequence(cfg.seed).spawn(scans)
    config_yaml = dump_yaml(cfg)
    rays = sweep_rays(sensor_model(group.sensor.model), group.sensor.rotation_hz)
    pose = mount_pose(group)
    if subrays > 0:
        dirs = SweepGeometry.from_pose(rays, pose, 2e-3, subrays).cast_directions
    else:
        dirs = np.ascontiguousarray(rays.directions @ pose[:3, :3].T.astype(np.float32))
    dirs = np.ascontiguousarray(dirs, np.float32)
    origins = np.ascontiguousarray(np.broadcast_to(pose[:3, 3].astype(np.float32), dirs.shape))
    far = np.full(len(dirs), 121.0, np.float32)
    device = embree_device()

    def bare_scene(seed):
        objs = build_objects(np.random.default_rng(seed), group, 0.1, np.array([0.0, 0.1]))
        scene = rtcore_scene.EmbreeScene(device)
        TriangleMesh(scene, np.concatenate([o.world_vertices(0.0)[o.mesh.faces] for o in objs]).astype(np.float32))
        scene.run(origins[:1], dirs[:1])  # commit: build the BVH outside the timing
        return scene

    gen_wall, gen_cpu, bare_wall, bare_cpu, ratios = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp, threadpool_limits(1):
        jobs = [SequenceJob(f"s{i:05d}", group, seed, Path(tmp) / f"s{i:05d}.mcap",
                            SequenceInfo(f"s{i:05d}", FORMAT_VERSION, "perf", GENERATOR_NAME, preset, i, "-",
                                         group.sensor.model), config_yaml)
                for i, seed in enumerate(seeds)]
        write_job(dataclasses.replace(jobs[0], path=Path(tmp) / "warm.mcap"))  # per-sensor caches, pools
        for r in range(repeat):
            # each repetition writes new files, as a dataset is written (replacing a file costs more)
            (Path(tmp) / f"r{r}").mkdir()
            for k, (job, seed) in enumerate(zip(jobs, seeds)):
                job = dataclasses.replace(job, path=Path(tmp) / f"r{r}" / job.path.name)
                scene = bare_scene(seed)
                sides = {}
                for side in (("gen", "bare") if (k + r) % 2 == 0 else ("bare", "gen")):
                    if side == "gen":
                        sides[side] = _timed(lambda: write_job(job))
                    else:
                        sides[side] = _timed(lambda: scene.run(origins, dirs, dists=far.copy(), output=1))
                del scene
                gen_wall.append(sides["gen"][0])
                gen_cpu.append(sides["gen"][1])
                bare_wall.append(sides["bare"][0])
                bare_cpu.append(sides["bare"][1])
                ratios.append(sides["bare"][0] / sides["gen"][0])
        mb = sum((Path(tmp) / "r0" / j.path.name).stat().st_size for j in jobs) / 1e6
    ms = lambda v: {k: 1e3 * x for k, x in spread(v).items()}  # noqa: E731
    return {
        "preset": preset, "scans": scans, "repeat": repeat, "rays_per_scan": len(dirs), "subrays": subrays,
        "blas_threads": 1, "ratio": spread(ratios),
        "generator_ms_per_scan": ms(gen_wall), "bare_embree_ms_per_scan": ms(bare_wall),
        "generator_cores": float(np.sum(gen_cpu) / np.sum(gen_wall)),
        "bare_embree_cores": float(np.sum(bare_cpu) / np.sum(bare_wall)),
        "generator_scans_per_s": float(1 / np.median(gen_wall)),
        "bare_embree_scans_per_s": float(1 / np.median(bare_wall)),
        "mcap_mb_written": mb, "load_average": list(os.getloadavg()),
    }


def _zstd_limit(path: Path):
    """A function reading ``path`` and zstd-decompressing each of its chunks, nothing else: the
    floor under any reader of the file (no CRC, no parsing). The chunk offsets come from the
    file's summary, read once, untimed, with the ``mcap`` library. It decompresses as fast as the
    skyscan reader does: a chunk of at least ``chunks.REUSE_MIN`` bytes into one buffer allocated
    once (~7 % faster than fresh bytes on ``maneuver``'s 4 MiB chunks), a smaller one in one shot."""
    import struct

    import zstandard
    from mcap.reader import make_reader

    from skyscan.format.chunks import REUSE_MIN

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chunks = [(c.chunk_start_offset, c.chunk_length, c.uncompressed_size)
              for c in summary.chunk_indexes] if summary else []
    dctx = zstandard.ZstdDecompressor()
    head = struct.Struct("<BQQQQIi")  # opcode, length, start, end, uncompressed size, crc, len(compression)
    buf = memoryview(bytearray(max((c[2] for c in chunks), default=0)))

    def limit() -> int:
        n = 0
        with open(path, "rb") as f:
            for start, length, _ in chunks:
                f.seek(start)
                raw = memoryview(f.read(length))
                _, _, _, _, size, _, clen = head.unpack_from(raw, 0)
                pos = head.size + clen + 8
                if size >= REUSE_MIN:
                    with dctx.stream_reader(raw[pos:]) as reader:
                        got = 0
                        while got < size:
                            k = reader.readinto(buf[got:size])
                            if not k:
                                break
                            got += k
                    n += got
                else:
                    n += len(dctx.decompress(raw[pos:], max_output_size=size))
        return n

    return limit


def perf_io(dataset: Path | None = None, repeat: int = 5) -> dict:
    """Reading through skyscan vs raw mcap iteration and vs the read + zstd floor, file by file.

    For every file and repetition the three sides run back to back (their order rotates), so that
    a busy machine slows all alike; per-file ratios (skyscan rate / other rate) are reported as
    min / median / max, with the CPU time of each side and the cost of opening a file. skyscan
    and ``mcap`` both check every chunk's CRC; the floor only reads and decompresses.
    """
    from mcap.reader import make_reader
    from threadpoolctl import threadpool_limits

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

    def raw(path) -> int:
        n = 0
        with open(path, "rb") as f:
            for _, _, m in make_reader(f, validate_crcs=True).iter_messages():
                n += len(m.data)
        return n

    def ours(sid) -> tuple[int, int]:
        frames = points = 0
        for fr in ds.frames(sid):
            frames += 1
            points += len(fr.points)
        return frames, points

    def opened(sid) -> None:
        with ds.open(sid):
            pass

    limits = [_zstd_limit(p) for p in paths]
    payload = sum(raw(p) for p in paths)  # warm every side's caches
    frames, points = map(sum, zip(*(ours(s) for s in ds.sequence_ids)))
    for lim in limits:
        lim()
    names = ("mcap", "skyscan", "zstd_floor", "open")
    wall = {k: [] for k in names}
    cpu = {k: [] for k in names}
    vs_mcap, vs_floor = [], []
    with threadpool_limits(1):
        for r in range(repeat):
            for k, (sid, path, lim) in enumerate(zip(ds.sequence_ids, paths, limits)):
                fns = {"mcap": lambda: raw(path), "skyscan": lambda: ours(sid), "zstd_floor": lim,
                       "open": lambda: opened(sid)}
                order = names[(k + r) % 3:3] + names[:(k + r) % 3] + ("open",)
                got = {}
                for side in order:
                    got[side] = _timed(fns[side])
                    wall[side].append(got[side][0])
                    cpu[side].append(got[side][1])
                vs_mcap.append(got["mcap"][0] / got["skyscan"][0])
                vs_floor.append(got["zstd_floor"][0] / got["skyscan"][0])
    tot = {k: np.sum(v) / repeat for k, v in wall.items()}
    out = {
        "dataset": str(dataset), "sequences": len(paths), "frames": frames, "points": points,
        "file_mb": size / 1e6, "payload_mb": payload / 1e6, "compression": "zstd chunks (4 MiB)",
        "bytes_per_frame": size / frames, "bytes_per_point": size / max(points, 1), "repeats": repeat,
        "ratio_vs_mcap": spread(vs_mcap), "ratio_vs_zstd_floor": spread(vs_floor),
        "mcap_frames_per_s": frames / tot["mcap"], "skyscan_frames_per_s": frames / tot["skyscan"],
        "zstd_floor_frames_per_s": frames / tot["zstd_floor"],
        "skyscan_mb_per_s": size / 1e6 / tot["skyscan"],
        "open_us": {k: 1e6 * v for k, v in spread(wall["open"]).items()},
        "cores": {k: float(np.sum(cpu[k]) / np.sum(wall[k])) for k in names},
        "load_average": list(os.getloadavg()),
    }
    if tmp is not None:
        tmp.cleanup()
    return out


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


def perf_pipeline(scans: int = 50, repeat: int = 3, preset: str = "paper") -> dict:
    """Descriptor + VoxNet inference, clusters per second: batched (all clusters of the scans at
    once) and one cluster at a time. The weights are untrained: the cost does not depend on them."""
    import torch

    from ..methods.pipelines import RbnnVoxNet
    from ..methods.rbnn import rbnn
    from ..methods.samples import ClusterBatch
    from ..methods.voxnet import VoxNet, VoxNetClassifier

    det = RbnnVoxNet()
    batches = []
    for xyz in _segment_frames(preset, False, scans, seed=2025):
        batches.append(ClusterBatch.from_labels(xyz, rbnn(xyz, det.radius, det.min_size)))
    batch = ClusterBatch.concat(batches)
    clf = VoxNetClassifier(threads=det.threads)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        clf.net_, clf.size_ = VoxNet(det.grid).eval(), det.grid
    det.classifier_ = clf

    def batched():
        return det.classify(det.describe(batch))

    singles = [batch.subset(np.array([i])) for i in range(len(batch))]

    def single():
        for b in singles:
            det.classify(det.describe(b))

    t_desc = _best(lambda: det.describe(batch), repeat)
    t_batch = _best(batched, repeat)
    t_single = _best(single, max(1, repeat - 2))
    m = len(batch)
    return {"clusters": m, "threads": det.threads, "describe_clusters_per_s": m / t_desc,
            "batched_clusters_per_s": m / t_batch, "single_clusters_per_s": m / t_single,
            "single_ms_per_cluster": 1e3 * t_single / m, "load_average": list(os.getloadavg())}


PIPELINES = ("rbnn-voxnet-kf", "rbnn-voxnet-corr", "rbnn-voxnet-ukf", "rbnn-voxnet-imm")


def perf_tracking(dataset: Path, detector: Path, frames: int | None = None, repeat: int = 3,
                  sensor_hz: float = 10.0, threads: int = 1) -> dict:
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
    made["rbnn-voxnet"].classifier_.threads = threads  # the same thread setting for all
    for name in PIPELINES:
        made[name] = registry.create(name, detector_checkpoint=str(detector), threads=threads).fit([])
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
           "torch_threads": threads, "methods": {}}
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


def _print_tracking(res: dict) -> None:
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


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict) and set(v) == {"min", "median", "max"}:
        return f"{v['min']:.4g} / {v['median']:.4g} / {v['max']:.4g}  (min / median / max)"
    if isinstance(v, dict):
        return "  ".join(f"{k}={_fmt(x)}" for k, x in v.items())
    if isinstance(v, list):
        return " ".join(_fmt(x) for x in v)
    return str(v)


def _print(title: str, rows: dict) -> None:
    print(title)
    for k, v in rows.items():
        print(f"  {k:<26} {_fmt(v)}")


#: The options each benchmark reads (besides --json); any other one given is refused rather than
#: silently ignored.
PERF_OPTIONS = {
    "generate": ("scans", "repeat", "preset", "subrays"),
    "io": ("dataset", "repeat"),
    "segment": ("scans", "repeat"),
    "classify": ("scans", "repeat"),
    "pipeline": ("dataset", "detector", "scans", "repeat"),
    "memory": ("dataset", "preset", "workers"),
    "workers": ("preset", "workers", "repeat"),
    "pool": ("preset", "workers", "repeat"),
}


def _check_options(args: argparse.Namespace) -> None:
    """One error for an option the benchmark does not read, or a count out of range."""
    takes = PERF_OPTIONS.get(args.what, ())
    given = [k for k in ("dataset", "scans", "repeat", "subrays", "detector", "preset", "workers")
             if getattr(args, k, None) is not None]
    stray = [k for k in given if k not in takes]
    if stray:
        said = ", ".join(f"--{k}" for k in stray)
        raise ConfigError(f"perf {args.what}: {said} {'does' if len(stray) == 1 else 'do'} not apply; it takes "
                          f"{', '.join(f'--{k}' for k in takes) or 'no option'} (and --json)")
    if args.what == "memory" and args.dataset is not None and (args.preset or args.workers):
        raise ConfigError("perf memory: --preset and --workers choose what to generate; with --dataset "
                          "nothing is generated")
    for flag, value, least in (("--repeat", args.repeat, 1), ("--scans", args.scans, 1),
                               ("--subrays", args.subrays, 0), ("--workers", args.workers, 1)):
        at_least(f"perf {args.what}: {flag}", value, least)


def run_perf(args: argparse.Namespace) -> int:
    _check_options(args)
    repeat = args.repeat or 3
    workers = args.workers or 2
    output_file(f"perf {args.what}: --json", args.json)  # before minutes of benchmark
    if args.what == "generate":
        res = perf_generate(scans=args.scans or 300, repeat=repeat, preset=args.preset or "paper",
                            subrays=args.subrays or 0)
        _print("perf generate (interleaved scene by scene, one BLAS thread each; ratio = bare Embree cast\n"
               "  time / generator time per scan, min/median/max; target >= 0.7)", res)
    elif args.what == "io":
        res = perf_io(args.dataset, repeat=repeat)
        _print("perf io (interleaved file by file; ratio = skyscan rate / other rate per file, min/median/max;\n"
               "  skyscan and mcap check CRCs; targets >= 0.9 vs mcap, >= 0.6 vs the zstd floor)", res)
    elif args.what == "segment":
        res = perf_segment(scans=args.scans or 20, repeat=repeat)
        _print("perf segment (one thread each, interleaved; ratio = DBSCAN time / RBNN time, target >= 20)", res)
    elif args.what == "classify":
        res = perf_pipeline(scans=args.scans or 50, repeat=repeat)
        _print("perf classify (voxel descriptors + VoxNet inference on CPU)", res)
    elif args.what == "pipeline":
        if args.dataset is None or args.detector is None:
            raise NotAvailableError("perf pipeline needs --dataset DIR (e.g. a canopy-pass dataset) and "
                                    "--detector CHECKPOINT (from skyscan track --train)")
        res = perf_tracking(args.dataset, args.detector, frames=args.scans, repeat=repeat)
        _print_tracking(res)
    elif args.what == "memory":
        from .perf_memory import perf_memory

        res = perf_memory(preset=args.preset or "paper", workers=workers, dataset=args.dataset)
        made = (f"read 1 .. all of the sequences of {args.dataset}" if args.dataset is not None else
                f"generate {res['preset']} with {workers} workers, then read 1 .. all of its sequences")
        _print(f"perf memory (peak RSS, MB: {made},\n"
               "  each in a fresh process; targets: <= 300 MB a worker, reading flat in the sequences read)", res)
    elif args.what == "workers":
        from .perf_workers import perf_workers

        res = perf_workers(preset=args.preset or "paper", workers=workers, repeat=repeat)
        _print(f"perf workers (skyscan generate {res['preset']}, --workers 1 vs {res['workers']}, interleaved run by "
               "run, fresh processes;\n  speedup = wall(1) / wall(W), min/median/max; target >= 1.8 with 2)", res)
    elif args.what == "pool":
        from .pool_timeline import main as perf_pool

        res = perf_pool(preset=args.preset or "paper", workers=workers, repeat=repeat)
        _print(f"perf pool (generate {res['preset']} with {res['workers']} workers, twice through one pool, each "
               "repetition a fresh process:\n  where its wall time goes, and the speed-up its parts allow, "
               "bound = T1 / TW predicted; min/median/max)", res)
    else:
        raise NotAvailableError(f"'skyscan perf {args.what}' is not available yet")
    if args.json:
        write_text(Path(args.json), json.dumps(res, indent=2) + "\n")
    return 0
