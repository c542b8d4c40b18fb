"""``skyscan perf workers``: how much a second worker speeds up ``skyscan generate``.

Each run is the whole command a user types (``skyscan generate PRESET --workers W`` into a new
folder, in a fresh process: start-up, writing, manifest), timed from outside; the runs with 1 and
with W workers alternate (their order flips every repetition), so outside load lands on both
alike. Besides the speed-up per pair, it reports what bounds it (Amdahl): the start-up of a
process that imports the generator (``python -c "import ..."``, timed the same way), which every
run pays once whatever its worker count, and the per-process warm-up (tree and drone pools, their
Embree structures), which every worker pays again.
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

#: What a generate run imports before its first scene.
_STARTUP = ("import skyscan.bench.cli, skyscan.generators.dataset, skyscan.generators.presets, "
            "embreex.rtcore_scene")


def _run(cmd: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + system, children included) seconds of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise SkyscanError(f"perf workers: {' '.join(cmd[2:])} failed (exit {done.returncode}): {last}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def perf_workers(preset: str = "paper", workers: int = 2, repeat: int = 3) -> dict:
    """Interleaved ``generate`` runs with 1 and ``workers`` workers; see the module docstring."""
    if workers < 2:
        raise ConfigError(f"perf workers compares 1 worker with more: --workers must be >= 2, got {workers}")
    resolve(preset)  # an unknown preset fails here, with the presets' own message
    wall: dict[int, list[float]] = {1: [], workers: []}
    cpu: dict[int, list[float]] = {1: [], workers: []}
    startup: list[float] = []
    speedup: list[float] = []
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
    s, t1 = statistics.median(startup), statistics.median(wall[1])
    # Amdahl: the start-up is paid once; the rest, at best, splits evenly over the workers
    bound = t1 / (s + (t1 - s) / workers)
    return {
        "preset": preset, "workers": workers, "repeat": repeat, "speedup": spread(speedup),
        "wall_s": {str(k): spread(v) for k, v in wall.items()},
        "cpu_s": {str(k): spread(v) for k, v in cpu.items()},
        "startup_s": spread(startup),
        "speedup_bound_from_startup": bound,
        "load_average": list(os.getloadavg()),
    }
