"""``view --save`` time and ``.rrd`` size per frame, against reading the same frames with skyscan's reader.

    python -m skyscan.bench.view_perf DATASET [--repeat 3] [--json FILE]

For each sequence, interleaved: (a) read every frame with :class:`~skyscan.format.SequenceReader`
(decoding every field, the reference), (b) write the sequence as a ``.rrd`` with
:func:`~skyscan.bench.view.save_rrd` (which reads it the same way, then logs it). Repeated
``--repeat`` times; reported as min / median / max per frame over the repeats, and the ratio
(b)/(a) from the same repeat. Sizes: ``.rrd`` and ``.mcap`` bytes per frame.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from skyscan.format import Dataset, SequenceReader
from .view import find_sources, save_rrd


def _read_all(path: Path) -> int:
    n = 0
    with SequenceReader(path) as r:
        for frame in r:
            n += len(frame.points) >= 0
    return n


def measure(root: Path, repeat: int = 3) -> dict:
    sources = find_sources(root)
    frames = sum(s.frames for s in sources)
    read_s, view_s, rrd_bytes = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            read_t = view_t = 0.0
            size = 0
            for s in sources:  # interleaved, item by item
                t0 = time.perf_counter()
                _read_all(s.path)
                read_t += time.perf_counter() - t0
                out = Path(tmp) / f"{s.sequence_id}.rrd"
                t0 = time.perf_counter()
                save_rrd([s], out, root.name, show_progress=False)
                view_t += time.perf_counter() - t0
                size += out.stat().st_size
                out.unlink()
            read_s.append(read_t / frames)
            view_s.append(view_t / frames)
            rrd_bytes.append(size / frames)
    ds = Dataset(root)
    mcap_bytes = sum(ds.path_of(s.sequence_id).stat().st_size for s in sources) / frames
    points = sum(s.points for s in ds.manifest.sequences) / frames
    ratio = np.array(view_s) / np.array(read_s)
    stats = lambda a: [float(np.min(a)), float(np.median(a)), float(np.max(a))]  # noqa: E731
    return {"dataset": str(root), "sequences": len(sources), "frames": frames,
            "points_per_frame": points, "repeat": repeat,
            "read_ms_per_frame": [1e3 * v for v in stats(read_s)],
            "view_save_ms_per_frame": [1e3 * v for v in stats(view_s)],
            "ratio_view_to_read": stats(ratio),
            "rrd_bytes_per_frame": float(np.median(rrd_bytes)), "mcap_bytes_per_frame": mcap_bytes}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    r = measure(args.dataset, args.repeat)
    fmt = lambda v: " / ".join(f"{x:.2f}" for x in v)  # noqa: E731
    print(f"{r['dataset']}: {r['sequences']} sequences, {r['frames']} frames, "
          f"{r['points_per_frame']:.0f} points per frame, {r['repeat']} repeats (min / median / max)")
    print(f"  read with skyscan's reader  {fmt(r['read_ms_per_frame'])} ms per frame")
    print(f"  view --save                 {fmt(r['view_save_ms_per_frame'])} ms per frame")
    print(f"  ratio view --save / read    {fmt(r['ratio_view_to_read'])}")
    print(f"  size per frame              .rrd {r['rrd_bytes_per_frame'] / 1e3:.1f} kB, "
          f".mcap {r['mcap_bytes_per_frame'] / 1e3:.1f} kB")
    if args.json:
        args.json.write_text(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
