"""``skyscan perf workers``: how much a second worker speeds up ``skyscan generate``.

Each run is the whole command a user types (``skyscan generate PRESET --workers W`` into a new
folder, in a fresh process: start-up, writing, manifest), timed from outside; the runs with 1 and
with W workers alternate (their order flips every repetition), so outside load lands on both
alike. Besides the speed-up per pair, it reports what bounds it (Amdahl): the start-up of a
process that imports the generator (``python -c "import ..."``, timed the same way), which every
run pays once whatever its worker count, and the per-process warm-up (tree and drone pools, their
Embree structures), which every worker pays again.

And what the machine itself gives W processes at that moment, measured in the same repetition:
one copy of a fixed CPU-bound job alone (:func:`reference_work`: Embree casts of an HDL-64E sweep at
a tree and NumPy work on the rays, like a generate worker's) against W copies started together,
``machine_speedup = W * alone / together``. The shared 2-core machines here do not always run two
processes at twice the speed of one (their vCPUs share hosts); ``speedup_vs_machine`` is the
pool's speed-up over the machine's, per repetition.
"""

from __future__ import annotations

import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from skyscan.errors import ConfigError, SkyscanError

from ..generators.presets import resolve
from .perf import spread

#: The reference job, as a command: what W processes of this kind can gain here, now.
_REFERENCE = "from skyscan.bench.perf_workers import reference_work; reference_work()"

#: What a generate run imports before its first scene.
_STARTUP = ("import skyscan.bench.cli, skyscan.generators.dataset, skyscan.generators.presets, "
            "embreex.rtcore_scene")


def _failed(cmd: list[str], code: int, stderr: str) -> SkyscanError:
    """One line for a timed command that failed: what it ran, its exit status, its last words."""
    last = (stderr.strip().splitlines() or ["(no message)"])[-1]
    return SkyscanError(f"perf workers: {' '.join(cmd[2:])} failed (exit {code}): {last}")


def _run(cmd: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + system, children included) seconds of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise _failed(cmd, done.returncode, done.stderr)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _run_together(cmd: list[str], copies: int) -> float:
    """Wall seconds of ``copies`` processes of ``cmd`` started together, until the last ends."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for _ in range(copies)]
    errors = [p.communicate()[1] for p in procs]
    wall = time.perf_counter() - t0
    for p, err in zip(procs, errors):
        if p.returncode != 0:
            raise _failed(cmd, p.returncode, err)
    return wall


def reference_work(casts: int = 200) -> int:
    """A fixed CPU-bound job of a generate worker's kind, about 1.5 s here: an Embree scene of one
    tree (seed 0), ``casts`` casts of a whole HDL-64E sweep at it from 8 m, and NumPy work on the
    hits and on every ray after each cast. Returns the hits, so nothing is optimised away."""
    import numpy as np
    from threadpoolctl import threadpool_limits

    from ..generators import meshes, raycast
    from ..generators.sensors import sensor_model, sweep_rays
    from ..generators.sweep import SweepGeometry

    with threadpool_limits(1):  # as a generate worker runs
        em = raycast.EmbreeMesh(meshes.tree(np.random.default_rng(0), 8.0, 2.5, 40.0))
        pose = np.eye(4)
        pose[:3, 3] = (-8.0, 0.0, 2.0)
        d = np.ascontiguousarray(SweepGeometry.from_pose(sweep_rays(sensor_model("hdl64e"), 10.0),
                                                         pose).cast_directions, np.float32)
        o = np.broadcast_to(pose[:3, 3].astype(np.float32), d.shape).copy()
        hits = 0
        for _ in range(casts):
            idx, t, _ = em.cast(o, d, 100.0)
            hits += len(idx)
            np.sort(np.linalg.norm(o[idx] + d[idx] * t[:, None], axis=1))
            w = d * np.float32(1.0001)
            np.sqrt((w * w).sum(axis=1))
    return hits


def perf_workers(preset: str = "paper", workers: int = 2, repeat: int = 3) -> dict:
    """Interleaved ``generate`` runs with 1 and ``workers`` workers; see the module docstring."""
    if workers < 2:
        raise ConfigError(f"perf workers compares 1 worker with more: --workers must be >= 2, got {workers}")
    resolve(preset)  # an unknown preset fails here, with the presets' own message
    wall: dict[int, list[float]] = {1: [], workers: []}
    cpu: dict[int, list[float]] = {1: [], workers: []}
    startup: list[float] = []
    speedup: list[float] = []
    machine: list[float] = []  # what the machine gave `workers` copies of the reference job
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeat):
            startup.append(_run([sys.executable, "-c", _STARTUP])[0])
            got = {}
            for w in ((1, workers) if r % 2 == 0 else (workers, 1)):
                out = Path(tmp) / f"w{w}"
                shutil.rmtree(out, ignore_errors=True)
                print(f"perf workers: run {r + 1}/{repeat}, {preset} with --workers {w} ...", file=sys.stderr)
                got[w] = _run([sys.executable, "-m", "skyscan.bench.cli", "generate", preset, "--out",
                               str(out), "--workers", str(w), "--no-progress"])
                wall[w].append(got[w][0])
                cpu[w].append(got[w][1])
            speedup.append(got[1][0] / got[workers][0])
            reference = [sys.executable, "-c", _REFERENCE]
            print(f"perf workers: run {r + 1}/{repeat}, the reference job alone and {workers} at once ...",
                  file=sys.stderr)
            if r % 2 == 0:
                alone, together = _run(reference)[0], _run_together(reference, workers)
            else:
                together, alone = _run_together(reference, workers), _run(reference)[0]
            machine.append(workers * alone / together)
    s, t1 = statistics.median(startup), statistics.median(wall[1])
    # Amdahl: the start-up is paid once; the rest, at best, splits evenly over the workers
    bound = t1 / (s + (t1 - s) / workers)
    return {
        "preset": preset, "workers": workers, "repeat": repeat, "speedup": spread(speedup),
        "wall_s": {str(k): spread(v) for k, v in wall.items()},
        "cpu_s": {str(k): spread(v) for k, v in cpu.items()},
        "startup_s": spread(startup),
        "speedup_bound_from_startup": bound,
        "machine_speedup": spread(machine),
        "speedup_vs_machine": spread([a / b for a, b in zip(speedup, machine)]),
        "load_average": list(os.getloadavg()),
    }
