"""``skyscan perf memory``: peak resident memory of generating (per worker) and of reading.

Reading should stream: its peak must not grow with the dataset, so the same dataset is read, each
time in a fresh process, up to a growing number of its sequences. Generation's figure is the
largest peak of any worker process (``RUSAGE_CHILDREN``), after a fresh worker pool has written
the whole preset.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

_READ = """
import resource, sys
from skyscan.format import Dataset
ds = Dataset(sys.argv[1])
frames = points = 0
for sid in ds.sequence_ids[:int(sys.argv[2])]:
    for fr in ds.frames(sid):
        frames += 1
        points += len(fr.points)
print(frames, points, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""

_GENERATE = """
import resource, sys
from pathlib import Path
from skyscan.generators.dataset import generate_dataset
from skyscan.generators.presets import resolve
cfg, preset = resolve(sys.argv[1])
generate_dataset(cfg, Path(sys.argv[2]), preset=preset, workers=int(sys.argv[3]))
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def _run(code: str, *args: str) -> list[int]:
    out = subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True, text=True)
    return [int(x) for x in out.stdout.split()]


def perf_memory(preset: str = "paper", workers: int = 2, dataset: Path | None = None) -> dict:
    """Peak RSS (MB) of ``generate preset --workers N`` (parent, largest worker) and of reading
    1, 10 %, 50 % and all of the sequences of the result (or of ``dataset``)."""
    with tempfile.TemporaryDirectory() as tmp:
        out: dict = {}
        if dataset is None:
            out.update(preset=preset, workers=workers)
            dataset = Path(tmp) / preset
            parent_kb, worker_kb = _run(_GENERATE, preset, str(dataset), str(workers))
            out["generate_parent_peak_mb"] = parent_kb / 1024
            out["generate_worker_peak_mb"] = worker_kb / 1024 if workers > 1 else parent_kb / 1024
        from skyscan.format import Dataset

        n = len(Dataset(dataset).sequence_ids)
        reads = {}
        for k in sorted({1, max(1, n // 10), max(1, n // 2), n}):
            frames, points, kb = _run(_READ, str(dataset), str(k))
            reads[k] = {"frames": frames, "points": points, "peak_mb": kb / 1024}
        out["dataset"] = str(dataset)
        out["read_peak_mb_by_sequences"] = {str(k): v["peak_mb"] for k, v in reads.items()}
        out["read_frames_by_sequences"] = {str(k): v["frames"] for k, v in reads.items()}
        out["load_average"] = list(os.getloadavg())
    return out
