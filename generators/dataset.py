"""Generate a whole dataset: plan its sequences, spawn their seeds, write them on a worker pool.

Determinism: sequence seeds are spawned, in plan order, from one ``SeedSequence(config.seed)``, and
every sequence is generated from its own seed alone, so the points and labels do not depend on the
worker count or on the order in which workers finish.

Jobs are planned lazily, a few ahead of the workers, so that a large dataset starts writing at once
and planning holds no more than the sequences in flight.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from skyscan.config import config_sha256, dump_yaml, to_dict
from skyscan.errors import ConfigError, DatasetExistsError, LayoutError, OutputError, SkyscanError
from skyscan.format import MANIFEST_NAME, DatasetWriter, Manifest, SequenceRecord, SequenceWriter, \
    exclusive, load_manifest
from skyscan.frame import SequenceInfo
from skyscan.version import FORMAT_VERSION, __version__

from .config import TEST_POOL_SEED_OFFSET, GeneratorConfig, GroupConfig
from .sequence import EPOCH_NS, frame_period_ns, generate_frames

GENERATOR_NAME = "skyscan.generators"
#: Track ids of sequence j are ``j * TRACK_STRIDE + 1 ...``: unique across a dataset.
TRACK_STRIDE = 1000
#: Licence of generated datasets (SPDX).
DATA_LICENCE = "CC-BY-4.0"


@dataclass(frozen=True)
class SequenceJob:
    """Everything a worker needs to write one sequence file."""

    sequence_id: str
    group: GroupConfig
    seed: np.random.SeedSequence
    path: Path
    info: SequenceInfo
    config_yaml: str
    start_ns: int = EPOCH_NS
    track_offset: int = 0


def plan(cfg: GeneratorConfig) -> list[tuple[str, GroupConfig]]:
    """(sequence id, group) of every sequence, in the dataset's order."""
    return list(iter_plan(cfg))


def iter_plan(cfg: GeneratorConfig) -> Iterator[tuple[str, GroupConfig]]:
    """:func:`plan`, one sequence at a time."""
    return ((f"{g.name}-{j:05d}", g) for g in cfg.groups for j in range(g.count))


def sequence_seed(cfg: GeneratorConfig, index: int) -> np.random.SeedSequence:
    """The seed of the ``index``-th sequence of the plan: ``SeedSequence(cfg.seed).spawn(n)[index]``
    without spawning the others."""
    return np.random.SeedSequence(cfg.seed, spawn_key=(index,))


def iter_start_times(cfg: GeneratorConfig) -> Iterator[int]:
    """First sweep time of every sequence in plan order (ns): each starts on a whole second, at
    least one second after the previous one ends, so sequences never overlap in time."""
    t = EPOCH_NS
    for g in cfg.groups:
        step = (-(-g.frames * frame_period_ns(g) // 1_000_000_000) + 1) * 1_000_000_000
        for _ in range(g.count):
            yield t
            t += step


def datasheet(cfg: GeneratorConfig) -> dict[str, str]:
    """What a generated dataset is, how it was made, and its known limits."""
    groups = ", ".join(f"{g.count} x {g.frames} frame(s) {g.scenario} ({g.sensor.model})"
                       for g in cfg.groups)
    return {
        "what": f"Synthetic LiDAR sweeps from a ground-based sensor with drones, trees and "
                f"primitives: {groups}; every point and object labelled.",
        "how": "skyscan's generator: procedural meshes ray cast with Embree, each ray at its own "
               "firing time, from the resolved config in config and the seed.",
        "limits": "Synthetic: procedural meshes and reflectivities; single (nearest) return, no "
                  "beam divergence, multipath, weather or sun noise; range noise and dropout from "
                  "a parametric model; Velodyne per-firing timing and per-laser vertical offsets "
                  "are not modelled (all lasers of a step fire at once from the optical centre).",
    }


def splits(cfg: GeneratorConfig) -> dict[str, list[str]]:
    """train/test membership: per group, a seeded shuffle cut at ``train_fraction``."""
    out: dict[str, list[str]] = {"train": [], "test": []}
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(0x5B117,)))
    for g in cfg.groups:
        ids = [f"{g.name}-{j:05d}" for j in range(g.count)]
        if g.split != "auto":
            out[g.split] += ids
            continue
        perm = rng.permutation(len(ids))
        n_train = int(round(cfg.train_fraction * len(ids)))
        out["train"] += [ids[k] for k in sorted(perm[:n_train])]
        out["test"] += [ids[k] for k in sorted(perm[n_train:])]
    return out


def test_pools(group: GroupConfig) -> GroupConfig:
    """The group with the test split's own tree, drone and bird pools."""
    scene = dataclasses.replace(group.scene,
                                tree_pool_seed=group.scene.tree_pool_seed + TEST_POOL_SEED_OFFSET,
                                drone_pool_seed=group.scene.drone_pool_seed + TEST_POOL_SEED_OFFSET,
                                confusers=dataclasses.replace(
                                    group.scene.confusers,
                                    pool_seed=group.scene.confusers.pool_seed + TEST_POOL_SEED_OFFSET))
    return dataclasses.replace(group, scene=scene)


def one_blas_thread() -> None:
    """Limit this process to one BLAS / OpenMP thread (a pool worker's initializer): with one
    worker per core, nested thread pools only fight for the cores."""
    threadpool_limits(1)


def write_job(job: SequenceJob) -> SequenceRecord:
    """Generate and write one sequence (runs in a worker process)."""
    try:
        with SequenceWriter(job.path, job.info, job.config_yaml,
                            box_lifetime_ns=frame_period_ns(job.group) * 3 // 2) as w:
            for frame in generate_frames(job.group, job.seed, start_ns=job.start_ns,
                                         track_offset=job.track_offset):
                if any(o.track_id - job.track_offset >= TRACK_STRIDE for o in frame.objects):
                    raise LayoutError(f"more than {TRACK_STRIDE - 1} objects in one scene")
                w.write(frame)
    except SkyscanError as e:  # say which sequence, keep the error's type
        raise type(e)(f"sequence {job.sequence_id}: {e}") from e
    except OSError as e:  # a full disk, a folder made read-only under us
        raise OutputError(f"sequence {job.sequence_id}: cannot write {e.filename or job.path} "
                          f"({e.strerror or e})") from None
    assert w.record is not None
    return w.record


def write_jobs(jobs: list[SequenceJob]) -> list[SequenceRecord]:
    """:func:`write_job` for a batch of sequences (one pool task: fewer round trips)."""
    return [write_job(job) for job in jobs]


def _batches(jobs: Iterator[SequenceJob], size: int) -> Iterator[list[SequenceJob]]:
    batch: list[SequenceJob] = []
    for job in jobs:
        batch.append(job)
        if len(batch) == size:
            yield batch
            batch = []
    if batch:
        yield batch


def generate_dataset(cfg: GeneratorConfig, out: Path, *, preset: str = "", mode: str = "new",
                     workers: int | None = None, executor: Any = None,
                     on_progress: Callable[[int, int], None] | None = None) -> Manifest:
    """Write the dataset ``cfg`` describes to ``out`` and return its manifest.

    Parameters
    ----------
    mode : {"new", "overwrite", "resume"}
        See :class:`skyscan.format.DatasetWriter`.
    workers : int, optional
        Processes; default the machine's cores. 1 runs in this process.
    executor : optional
        Where the sequences are written: an object whose ``pool(workers)`` is a context manager
        with ``submit(fn, *args) -> Future``, and whose ``lost_worker`` names the exceptions by
        which that pool reports a dead worker (``skyscan.bench.executors``: local or Ray); default
        a local process pool. The files do not depend on it.
    on_progress : callable(done, total), optional
        Called after every sequence (including those kept from an interrupted run).
    """
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1 (or None for one per core), got {workers}")
    created = not Path(out).exists()
    with exclusive(Path(out)):  # one writer at a time, whatever the modes
        if mode == "resume" and (Path(out) / MANIFEST_NAME).is_file():
            done = load_manifest(Path(out))  # already complete: resuming is a no-op for the same config
            if done.config != to_dict(cfg):
                raise DatasetExistsError(f"{out}: is a complete dataset of another config; use --overwrite")
            if on_progress:
                on_progress(len(done.sequences), len(done.sequences))
            return done
        digest = config_sha256(cfg)
        writer = DatasetWriter(Path(out), digest, mode=mode)  # type: ignore[arg-type]
        try:
            return _write_dataset(cfg, writer, preset, workers, executor, on_progress, dump_yaml(cfg),
                                  digest)
        except Exception:
            if mode == "new" and not writer.completed:  # nothing to resume: leave no folder behind
                writer.discard(remove_root=created)
            raise


def _write_dataset(cfg: GeneratorConfig, writer: DatasetWriter, preset: str, workers: int | None,
                   executor: Any, on_progress: Callable[[int, int], None] | None, config_yaml: str,
                   digest: str) -> Manifest:
    """:func:`generate_dataset`'s writing, with the output folder locked and opened."""
    out = writer.root
    split = splits(cfg)
    test_ids = set(split["test"]) if cfg.disjoint_pools else set()

    kept = writer.completed  # from an interrupted run

    def jobs() -> Iterator[SequenceJob]:
        for i, ((sid, group), start) in enumerate(zip(iter_plan(cfg), iter_start_times(cfg))):
            if sid in kept:
                continue
            seed = sequence_seed(cfg, i)
            if sid in test_ids:
                group = test_pools(group)
            info = SequenceInfo(sequence_id=sid, format_version=FORMAT_VERSION,
                                skyscan_version=__version__, generator=GENERATOR_NAME, preset=preset,
                                seed=int(seed.generate_state(1)[0]), config_sha256=digest,
                                sensor=group.sensor.model)
            yield SequenceJob(sid, group, seed, writer.sequence_path(sid), info, config_yaml,
                              start_ns=start, track_offset=i * TRACK_STRIDE)

    total = sum(g.count for g in cfg.groups)
    done = len(kept)
    if on_progress:
        on_progress(done, total)
    workers = workers or os.cpu_count() or 1
    if workers == 1 or total - done <= 1:
        with threadpool_limits(1):  # the sequences are the parallelism; BLAS threads only contend
            for job in jobs():
                writer.add(write_job(job))
                done += 1
                if on_progress:
                    on_progress(done, total)
    else:
        pool_cm = executor.pool(workers) if executor is not None else \
            ProcessPoolExecutor(workers, initializer=one_blas_thread)
        # sequences go out in batches (at least 8 per worker, at most 16 sequences each), so
        # that a dataset of many short sequences does not spend its time on round trips
        size = max(1, min(16, (total - done) // (8 * workers)))
        lost_worker = executor.lost_worker if executor is not None else (BrokenProcessPool,)
        with pool_cm as pool:
            try:
                pending = set()
                queue = _batches(jobs(), size)
                for batch in queue:  # keep a bounded number in flight, so an interrupt loses little
                    pending.add(pool.submit(write_jobs, batch))
                    if len(pending) >= 2 * workers:
                        break
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in finished:
                        for record in f.result():
                            writer.add(record)
                            done += 1
                            if on_progress:
                                on_progress(done, total)
                        nxt = next(queue, None)
                        if nxt is not None:
                            pending.add(pool.submit(write_jobs, nxt))
            except lost_worker:  # from a result or from submit: the pool is gone either way
                raise OutputError(f"{out}: a worker process died (killed by the system, out of "
                                  "memory?); the sequences written so far are kept: rerun with "
                                  "--resume") from None
    return writer.finish(name=cfg.name, dataset_version=cfg.dataset_version, seed=cfg.seed,
                         preset=preset, config=to_dict(cfg), order=[s for s, _ in iter_plan(cfg)],
                         splits=split, licence=DATA_LICENCE, datasheet=datasheet(cfg))
