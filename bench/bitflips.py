"""Random single-bit flips of a real file, read back the way skyscan reads it: how many still read,
and whether any reads as other data. The figures in the README's integrity notes come from here.

    python -m skyscan.bench.bitflips sequence DATASET FILE.mcap [--flips N] [--seed S]
    python -m skyscan.bench.bitflips predictions FILE.mcap [--flips N] [--seed S]
    python -m skyscan.bench.bitflips checkpoint FILE.pt [--flips N] [--seed S]

``sequence`` copies the dataset's manifest, links its other files, and for each flip that still
reads whole runs ``validate`` (which must reject it); ``predictions`` and ``checkpoint`` compare
what a flip that reads gives with what the intact file gives (it must be the same, or an error).
"""

from __future__ import annotations

import argparse
import hashlib
import random
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from skyscan.errors import SkyscanError


def flipped(data: bytes, rng: random.Random) -> bytes:
    """``data`` with one random bit flipped."""
    k = rng.randrange(len(data))
    return data[:k] + bytes([data[k] ^ (1 << rng.randrange(8))]) + data[k + 1:]


def _sequence_reader(dataset: Path, name: str, work: Path) -> tuple[Path, Callable[[Path], str]]:
    import skyscan
    from skyscan.format import validate_dataset

    (work / "sequences").mkdir()
    shutil.copy(dataset / "dataset.yaml", work)
    for p in (dataset / "sequences").iterdir():
        if p.name != name:
            (work / "sequences" / p.name).symlink_to(p.resolve())

    def read(path: Path) -> str:
        for f in skyscan.open(path).frames():
            _ = f.points.xyz, f.objects
        return "valid" if validate_dataset(work).ok else "rejected by validate"
    return work / "sequences" / name, read


def _predictions_digest(p: Path) -> str:
    """sha256 of what ``read_predictions`` gives."""
    from skyscan.format.predictions import read_predictions

    info, frames = read_predictions(p)
    h = hashlib.sha256(repr(info).encode())
    for f in frames:
        h.update(repr((f.timestamp_ns, f.tracks)).encode() + f.clusters.tobytes())
        for k in ("center", "extent", "num_points", "score"):
            h.update(getattr(f.detections, k).tobytes())
    return h.hexdigest()


def _checkpoint_digest(p: Path) -> str:
    """sha256 of the parameters and weights ``VoxNetClassifier.load`` gives."""
    from skyscan.methods.voxnet import VoxNetClassifier

    clf = VoxNetClassifier.load(p)
    h = hashlib.sha256(repr(clf.get_params()).encode())
    for name, t in clf.net_.state_dict().items():
        h.update(name.encode() + t.numpy().tobytes())
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skyscan.bench.bitflips", description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=["sequence", "predictions", "checkpoint"])
    ap.add_argument("paths", nargs="+", type=Path, help="DATASET FILE for sequence; FILE otherwise")
    ap.add_argument("--flips", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.flips < 1:
        ap.error(f"--flips must be >= 1, got {args.flips}")
    if args.kind == "sequence":
        if len(args.paths) != 2 or not (args.paths[0] / "dataset.yaml").is_file():
            ap.error("sequence takes DATASET FILE.mcap: a dataset folder and one of its sequence files")
        if not (args.paths[0] / "sequences" / args.paths[1].name).is_file():
            ap.error(f"{args.paths[1].name}: not a sequence file of {args.paths[0]}")
    elif len(args.paths) != 1 or not args.paths[0].is_file():
        ap.error(f"{args.kind} takes one FILE: {' '.join(map(str, args.paths))} is not one")
    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if args.kind == "sequence":
            dataset, name = args.paths[0], args.paths[1].name
            target, read = _sequence_reader(dataset, name, work)
            intact = (dataset / "sequences" / name).read_bytes()
            want = "rejected by validate"
        else:
            source = args.paths[0]
            read = _predictions_digest if args.kind == "predictions" else _checkpoint_digest
            intact, target = source.read_bytes(), work / source.name
            try:
                want = read(source)
            except SkyscanError as e:
                ap.error(f"the intact file does not read: {e}")
        counts = {"error": 0, "same": 0, "OTHER DATA": 0, "TRACEBACK": 0}
        for _ in range(args.flips):
            target.write_bytes(flipped(intact, rng))
            try:
                got = read(target)
            except SkyscanError:
                counts["error"] += 1
                continue
            except Exception:  # anything but skyscan's one-line errors is a bug too
                counts["TRACEBACK"] += 1
                continue
            counts["same" if got == want else "OTHER DATA"] += 1
    print(f"{args.flips} single-bit flips of {args.paths[-1]} ({len(intact)} bytes, seed {args.seed}): "
          f"{counts['error']} an error on reading, {counts['same'] + counts['OTHER DATA']} read, of which "
          + (f"{counts['same']} rejected by validate and {counts['OTHER DATA']} valid"
             if args.kind == "sequence" else f"{counts['same']} the same and {counts['OTHER DATA']} other data")
          + (f"; {counts['TRACEBACK']} ended in another exception than skyscan's" if counts["TRACEBACK"] else ""))
    return 1 if counts["OTHER DATA"] or counts["TRACEBACK"] else 0


if __name__ == "__main__":
    sys.exit(main())
