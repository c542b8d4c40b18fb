"""Where the wall time of ``skyscan generate --workers W`` goes, measured inside the pool.

    skyscan perf pool [--preset PRESET] [--workers W] [--repeat R] [--json FILE]

``skyscan perf workers`` times whole commands from outside; this tells what bounds their
speed-up. Each repetition is a fresh interpreter (so the imports are the ones a user pays) that
writes the preset twice through one process pool of W workers, made as ``generate`` makes its
own (``initializer=one_blas_thread``), timing every batch of sequences inside its worker:

- pass 1 is exactly what ``generate`` does: each worker builds the preset's pools (tree, drone and
  confuser meshes, and their Embree structures) as its scenes first need them;
- pass 2 writes the same dataset into another folder with the same workers, now warm: what is
  left is the scenes' own work.

From the two passes: each worker's warm-up (``(busy in pass 1 - busy in pass 2) / W``), the scene
work ``S`` (all workers' busy time in pass 2), the fork (pass 1's first batch start), and the
finish (the manifest, after the last result). Amdahl with these parts, for a pool in which every
worker must build its own pools::

    T1 = imports + warm-up + S + finish
    TW = imports + fork + warm-up + S / W + finish      bound = T1 / TW

``pool_loss_s`` is pass 1's measured time (imports + generate) minus ``TW``: what scheduling, the
parent's own work and the workers contending for the machine cost on top. Every figure is
min / median / max over the repetitions.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

_T0 = time.monotonic()  # the child's imports are timed from here (the interpreter's own start is not)


def _child(preset: str, workers: int) -> dict:
    """One repetition, in this process: imports, then pass 1 and pass 2 through one pool."""
    import tempfile
    from concurrent.futures import Future, ProcessPoolExecutor
    from contextlib import contextmanager
    from pathlib import Path

    from ..generators.dataset import generate_dataset, one_blas_thread
    from ..generators.presets import resolve

    imports = time.monotonic() - _T0
    cfg, name = resolve(preset)
    batches: list[tuple[int, float, float, int]] = []  # (pid, start, end, sequences)

    class Timed:
        """An executor for :func:`generate_dataset`: one pool for both passes, every batch timed
        in its worker."""

        lost_worker = ()  # a worker's death fails the pass with the worker's own error

        def __init__(self, pool):
            self._pool = pool

        @contextmanager
        def pool(self, n):
            yield self

        def submit(self, fn, jobs):
            out: Future = Future()

            def done(f):
                try:
                    pid, start, end, result = f.result()
                except BaseException as e:  # the pass fails with the worker's own error
                    out.set_exception(e)
                    return
                batches.append((pid, start, end, len(jobs)))
                out.set_result(result)

            self._pool.submit(_timed_batch, fn, jobs).add_done_callback(done)
            return out

    passes = []
    with tempfile.TemporaryDirectory() as tmp, \
            ProcessPoolExecutor(workers, initializer=one_blas_thread) as pool:
        ex = Timed(pool)
        for k in (1, 2):
            batches.clear()
            t0 = time.monotonic()
            generate_dataset(cfg, Path(tmp) / f"pass{k}", preset=name, workers=workers, executor=ex)
            passes.append(pass_figures(batches, t0, time.monotonic()))
    return figures(imports, passes[0], passes[1], workers)


def pass_figures(batches: list[tuple[int, float, float, int]], t0: float, t1: float) -> dict:
    """One pass from its batches, each (worker pid, start, end, sequences), that ran between
    ``t0`` and ``t1``: its ``wall``, ``fork`` (to the first batch's start), ``finish`` (from the
    last batch's end), ``busy`` per worker, ``sequences`` and ``per_sequence`` (the median batch's
    seconds a sequence)."""
    import statistics

    busy: dict[int, float] = {}
    for pid, start, end, _ in batches:
        busy[pid] = busy.get(pid, 0.0) + end - start
    return {"wall": t1 - t0, "fork": min(b[1] for b in batches) - t0,
            "finish": t1 - max(b[2] for b in batches), "busy": busy,
            "sequences": sum(b[3] for b in batches),
            "per_sequence": statistics.median((b[2] - b[1]) / b[3] for b in batches)}


def figures(imports: float, first: dict, warm: dict, workers: int) -> dict:
    """The figures of one repetition from its two passes (see the module docstring).

    ``first`` and ``warm``: each pass's ``wall``, ``fork`` and ``finish`` (s), ``busy`` (worker ->
    s), ``sequences`` and ``per_sequence`` (the median batch's seconds a sequence).
    """
    scenes = sum(warm["busy"].values())
    warmup = (sum(first["busy"].values()) - scenes) / workers
    t1 = imports + warmup + scenes + first["finish"]
    tw = imports + first["fork"] + warmup + scenes / workers + first["finish"]
    return {"imports_s": imports, "generate_s": first["wall"], "generate_pass2_s": warm["wall"],
            "fork_s": first["fork"],
            "warmup_s": warmup, "scenes_s": scenes, "finish_s": first["finish"],
            "busy_s": sorted(first["busy"].values()), "sequences": first["sequences"],
            "sequences_pass2": warm["sequences"], "sequence_ms_pass1": 1e3 * first["per_sequence"],
            "sequence_ms_pass2": 1e3 * warm["per_sequence"], "predicted_1_s": t1,
            "predicted_w_s": tw, "bound": t1 / tw, "measured_w_s": imports + first["wall"],
            "pool_loss_s": imports + first["wall"] - tw}


def _timed_batch(fn, jobs):
    """``fn(jobs)`` in a worker, with its pid and its start and end (``time.monotonic``, one clock
    for every process of the machine)."""
    start = time.monotonic()
    result = fn(jobs)
    return os.getpid(), start, time.monotonic(), result


def main(preset: str = "paper", workers: int = 2, repeat: int = 3) -> dict:
    """``repeat`` fresh interpreters, each one repetition; the figures as min / median / max."""
    from skyscan.errors import ConfigError, SkyscanError

    from ..generators.presets import resolve
    from .perf import spread

    if workers < 2:
        raise ConfigError(f"a pool needs --workers >= 2, got {workers}")
    if repeat < 1:
        raise ConfigError(f"--repeat must be >= 1, got {repeat}")
    resolve(preset)  # an unknown preset fails here, with the presets' own message
    runs = []
    for r in range(repeat):
        print(f"perf pool: repetition {r + 1}/{repeat}, {preset} with {workers} workers ...",
              file=sys.stderr)
        done = subprocess.run([sys.executable, "-m", "skyscan.bench.pool_timeline", "--child", preset,
                               str(workers)], capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise SkyscanError(f"perf pool: repetition {r + 1} failed (exit {done.returncode}): {last}")
        runs.append(json.loads(done.stdout))
    out: dict = {"preset": preset, "workers": workers, "repeat": repeat,
                 "sequences": runs[0]["sequences"], "sequences_pass2": runs[0]["sequences_pass2"]}
    for key in runs[0]:
        if (key.endswith("_s") and key != "busy_s") or key in ("bound", "sequence_ms_pass1", "sequence_ms_pass2"):
            out[key] = spread([run[key] for run in runs])
    out["busy_spread_s"] = spread([run["busy_s"][-1] - run["busy_s"][0] for run in runs])
    out["load_average"] = list(os.getloadavg())
    return out


def _cli(argv: list[str]) -> int:
    """One repetition (``--child PRESET W``), run by :func:`main` in a fresh interpreter: its
    figures as one JSON line. The command users run is ``skyscan perf pool``."""
    if argv[:1] != ["--child"] or len(argv) != 3:
        print("usage: skyscan perf pool [--preset P] [--workers W] [--repeat R] (this module is its "
              "child: --child PRESET W)", file=sys.stderr)
        return 2
    print(json.dumps(_child(argv[1], int(argv[2]))))
    return 0


if __name__ == "__main__":
    sys.exit(_cli(sys.argv[1:]))
