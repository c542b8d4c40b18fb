"""Benchmarks of the Python API: random access vs streaming, DataLoader vs the plain reader.

``python -m skyscan.bench.api_perf [--dataset DIR] [--repeat N] [--json FILE]``

1. Random access: the time to get frame i of a 100-frame sequence by ``seq[i]`` (opening the file
   and building its frame index included, the manifest not read) against opening it and streaming frames 0..i, the only
   way the plain reader has; the two are interleaved item by item.
2. Throughput in frames/s: iterating the plain reader against a ``DataLoader`` over
   :class:`skyscan.torch.FrameDataset` (batch 4, :func:`collate_ragged`) with 0 and 2 workers,
   interleaved per repeat, every side with one torch thread; steady state (persistent workers),
   with the first epoch, which starts the workers, reported on its own; and the floor, 2 workers
   handing over ready-made items of the same size.

Without ``--dataset`` it generates one 100-frame ``maneuver`` sequence (os128) in a temporary folder.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from .perf import spread


def _generate(root: Path) -> Path:
    from ..generators.dataset import generate_dataset
    from ..generators.presets import resolve

    cfg, preset = resolve("maneuver", seed=1)
    g = dataclasses.replace(cfg.groups[0], count=1, frames=100, split="test")
    cfg = dataclasses.replace(cfg, groups=(g,))
    generate_dataset(cfg, root, preset=preset, workers=1)
    return root


def random_access(root: Path, frames: list[int], repeat: int) -> dict:
    from skyscan.api import Dataset, open as open_sequence
    from skyscan.format import SequenceReader

    path = Dataset(root)[0].path
    out = {i: {"index": [], "stream": []} for i in frames}
    for _ in range(repeat):
        for i in frames:
            t0 = time.perf_counter()
            with open_sequence(path) as seq:
                seq[i]
            t1 = time.perf_counter()
            with SequenceReader(path) as r:
                for k, _frame in enumerate(r):
                    if k == i:
                        break
            t2 = time.perf_counter()
            out[i]["index"].append(t1 - t0)
            out[i]["stream"].append(t2 - t1)
    return {i: {"index_ms": spread([1e3 * x for x in v["index"]]),
                "stream_ms": spread([1e3 * x for x in v["stream"]]),
                "ratio_stream_over_index": spread([s / x for s, x in zip(v["stream"], v["index"])])}
            for i, v in out.items()}


def throughput(root: Path, repeat: int) -> dict:
    import torch
    from torch.utils.data import DataLoader

    from skyscan.format import SequenceReader
    from skyscan.torch import FrameDataset, collate_ragged

    torch.set_num_threads(1)
    ds = FrameDataset(root)
    paths = [s.path for s in ds.dataset.sequences]
    n = len(ds)
    loaders = {w: DataLoader(ds, batch_size=4, num_workers=w, collate_fn=collate_ragged,
                             persistent_workers=w > 0, worker_init_fn=_one_thread)
               for w in (0, 2)}
    # the floor: 2 workers handing over ready-made items of the same size (no file, no decoding)
    loaders["2, empty"] = DataLoader(_Ready(ds[0], n), batch_size=4, num_workers=2,
                                     collate_fn=collate_ragged, persistent_workers=True,
                                     worker_init_fn=_one_thread)
    startup = {}
    for w, loader in loaders.items():  # first epoch: starts the workers, opens the files
        t0 = time.perf_counter()
        assert sum(len(b["frame"]) for b in loader) == n
        startup[w] = time.perf_counter() - t0
    runs: dict[str, list[float]] = {"plain reader": [], "DataLoader, 0 workers": [],
                                    "DataLoader, 2 workers": [], "DataLoader, 2, empty": []}
    for _ in range(repeat):  # steady state, interleaved
        t0 = time.perf_counter()
        for p in paths:
            with SequenceReader(p) as r:
                for _frame in r:
                    pass
        runs["plain reader"].append(n / (time.perf_counter() - t0))
        for w, loader in loaders.items():
            t0 = time.perf_counter()
            assert sum(len(b["frame"]) for b in loader) == n
            key = f"DataLoader, {w}" if isinstance(w, str) else f"DataLoader, {w} workers"
            runs[key].append(n / (time.perf_counter() - t0))
    ref = runs["plain reader"]
    out = {k: {"frames_per_s": spread(v), "ratio_to_plain": spread([a / b for a, b in zip(v, ref)])}
           for k, v in runs.items()}
    out["first epoch s"] = {f"{w} workers": t for w, t in startup.items() if not isinstance(w, str)}
    return out


class _Ready:
    """``n`` copies of one item: a DataLoader's own cost of moving items of that size."""

    def __init__(self, item: dict, n: int):
        self.item, self.n = item, n

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, k: int) -> dict:
        return {**self.item, "frame": k}


def _one_thread(_worker: int) -> None:
    import torch

    torch.set_num_threads(1)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m skyscan.bench.api_perf")
    p.add_argument("--dataset", type=Path, default=None)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.dataset or _generate(Path(tmp) / "seq100")
        from skyscan.api import Dataset

        seq = Dataset(root)[0]
        frames = [i for i in (0, 10, 25, 50, 75, 99) if i < len(seq)]
        points = np.mean([len(f.points) for f in seq])
        ra = random_access(root, frames, args.repeat)
        tp = throughput(root, args.repeat)
    print(f"sequence {seq.id}: {len(seq)} frames, {points:.0f} points a frame; {args.repeat} repeats")
    print(f"{'frame':>6} {'seq[i] ms (min/med/max)':>26} {'stream to i ms':>24} {'stream / seq[i]':>20}")
    for i, r in ra.items():
        a, b, c = r["index_ms"], r["stream_ms"], r["ratio_stream_over_index"]
        print(f"{i:>6} {a['min']:8.1f} {a['median']:7.1f} {a['max']:8.1f} {b['min']:8.1f} "
              f"{b['median']:7.1f} {b['max']:7.1f} {c['min']:6.1f} {c['median']:6.1f} {c['max']:6.1f}")
    first = tp.pop("first epoch s")
    for k, r in tp.items():
        a, c = r["frames_per_s"], r["ratio_to_plain"]
        print(f"{k:<24} {a['min']:7.0f} {a['median']:7.0f} {a['max']:7.0f} frames/s   "
              f"x{c['min']:.2f} {c['median']:.2f} {c['max']:.2f} of the plain reader")
    print("first epoch (worker start-up included): " + ", ".join(f"{k} {v:.2f} s" for k, v in first.items()))
    tp["first epoch s"] = first
    if args.json:
        args.json.write_text(json.dumps({"random_access": ra, "throughput": tp}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
