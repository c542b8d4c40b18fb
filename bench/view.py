"""``skyscan view``: a dataset (and a run over it) in Rerun, natively.

Rerun's own MCAP importer keeps our points and transforms but drops the extra point fields and the
``foxglove.SceneUpdate`` boxes, so this logs every frame through the Rerun SDK instead: one
recording per sequence, all on the ``sensor_time`` timeline, sent column-wise (``send_columns``) a
batch of frames at a time. See :mod:`.rerun_columns` for the entities.

Without ``--save`` a viewer is spawned; with it, the recordings go to one ``.rrd`` file (written
under a temporary name and renamed when complete) and no window opens.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from skyscan.errors import FormatError, SkyscanError
from skyscan.format import Dataset, SequenceReader
from skyscan.format.atomic import commit, temp_path
from skyscan.format.predictions import PREDICTIONS_DIR, read_predictions
from skyscan.frame import Frame
from skyscan.results import FrameResult
from . import rerun_columns as cols
from .progress import progress
from .run import RUN_FILE, dataset_mismatch, read_run_record

APPLICATION_ID = "skyscan"
#: Frames per ``send_columns`` call: bounded memory on long sequences, few calls on short ones.
BATCH_FRAMES = 25
#: Positions kept in a track's trail (2 s at 10 Hz).
TRAIL_FRAMES = 20


class ViewError(SkyscanError):
    """A dataset or run cannot be shown or saved (a missing sequence, a failed ``.rrd`` merge)."""


@dataclass(frozen=True)
class Source:
    """One sequence to show: its id, its file, its frame count, and the run's predictions for it."""

    sequence_id: str
    path: Path
    frames: int
    predictions: Path | None = None


def find_sources(path: Path, run_dir: Path | None = None, sequences: list[str] | None = None) -> list[Source]:
    """The sequences of a dataset folder or a single sequence file, optionally with a run's predictions.

    With a run, only the sequences it predicted are shown (a run covers the test split); a sequence
    asked for by name that the run did not predict is an error.
    """
    path = Path(path)
    ds = None
    if path.is_file():
        with SequenceReader(path) as r:
            found = [Source(r.info.sequence_id, path, r.num_frames)]
    else:
        ds = Dataset(path)
        found = [Source(s.id, ds.path_of(s.id), s.frames) for s in ds.manifest.sequences]
    if sequences:
        unknown = [s for s in sequences if s not in {f.sequence_id for f in found}]
        if unknown:
            raise ViewError(f"{path}: no sequence {', '.join(map(repr, unknown))}")
        found = [s for s in found if s.sequence_id in set(sequences)]
    if run_dir is None:
        return found
    run_dir = Path(run_dir)
    if not (run_dir / RUN_FILE).is_file():
        raise ViewError(f"{run_dir}: not a finished run folder (no {RUN_FILE})")
    if ds is not None:  # a run over another dataset would fail frame by frame; say so at once
        problem = dataset_mismatch(ds, read_run_record(run_dir), run_dir)
        if problem:
            raise ViewError(problem)
    pred = {s.sequence_id: run_dir / PREDICTIONS_DIR / f"{s.sequence_id}.mcap" for s in found}
    missing = [sid for sid, p in pred.items() if not p.is_file()]
    if sequences and missing:
        raise ViewError(f"{run_dir}: no predictions for sequence {', '.join(map(repr, missing))}")
    out = [Source(s.sequence_id, s.path, s.frames, pred[s.sequence_id]) for s in found
           if s.sequence_id not in missing]
    if not out:
        raise ViewError(f"{run_dir}: predicts none of the sequences of {path}")
    return out


def blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Spatial3DView(origin=cols.WORLD, name="scene"), collapse_panels=False)


def _batches(it: Iterator, n: int) -> Iterator[list]:
    while batch := list(islice(it, n)):
        yield batch


def _frames_and_results(source: Source) -> Iterator[tuple[Frame, FrameResult | None]]:
    """Frames of the sequence, each with the run's result for it (None without a run)."""
    results = {}
    if source.predictions is not None:
        _, listed = read_predictions(source.predictions)
        results = {r.timestamp_ns: r for r in listed}
    with SequenceReader(source.path) as reader:
        for frame in reader:
            result = results.get(frame.timestamp_ns)
            if source.predictions is not None and (
                    result is None or len(result.clusters) != len(frame.points)):
                raise FormatError(f"{source.predictions}: no prediction for the frame at "
                                  f"{frame.timestamp_ns} ns of {source.path.name}, or one for "
                                  "another number of points")
            yield frame, result


def log_sequence(rec: rr.RecordingStream, source: Source, on_frames=None) -> int:
    """Log one sequence (and its predictions) into ``rec``; returns the frames logged."""
    rec.send_recording_name(source.sequence_id)
    rec.log("/", cols.annotation_context(), static=True)
    rec.log(cols.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    history: dict[int, list] = {}
    done = 0
    for batch in _batches(_frames_and_results(source), BATCH_FRAMES):
        frames = [f for f, _ in batch]
        times = cols.time_columns([f.timestamp_ns for f in frames], range(done, done + len(frames)))
        rec.send_columns(cols.SENSOR, indexes=times, columns=cols.pose_columns(frames))
        clusters = None if source.predictions is None else [r.clusters for _, r in batch]
        rec.send_columns(cols.POINTS, indexes=times, columns=cols.point_columns(frames, clusters))
        rec.send_columns(cols.LABELS, indexes=times, columns=cols.label_columns(frames))
        if source.predictions is not None:
            results = [r for _, r in batch]
            rec.send_columns(cols.DETECTIONS, indexes=times,
                             columns=cols.detection_columns([r.detections for r in results]))
            for entity, columns in cols.track_columns([r.tracks for r in results], TRAIL_FRAMES,
                                                      history).items():
                rec.send_columns(entity, indexes=times, columns=columns)
        done += len(frames)
        if on_frames:
            on_frames(len(frames))
    return done


def _recording(dataset: str, source: Source) -> rr.RecordingStream:
    return rr.RecordingStream(APPLICATION_ID, recording_id=f"{dataset}/{source.sequence_id}")


def _merge(parts: list[Path], out: Path) -> None:
    """One ``.rrd`` holding every recording, through the ``rerun`` tool that ships with rerun-sdk."""
    cmd = [sys.executable, "-m", "rerun_cli", "rrd", "merge", *map(str, parts), "-o", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise ViewError(f"{out}: rerun rrd merge failed ({last})")


def save_rrd(sources: list[Source], out: Path, dataset: str, show_progress: bool | None = None) -> int:
    """Write every source as its own recording into one ``.rrd`` at ``out``; returns frames written."""
    out = Path(out)
    if out.suffix != ".rrd":
        raise ViewError(f"{out}: --save wants a file name ending in .rrd")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path(out)
    bar = progress(sum(s.frames for s in sources), f"view {dataset}", enabled=show_progress, unit="frame")
    frames = 0
    try:
        with tempfile.TemporaryDirectory(dir=out.parent, prefix=".rrd-parts-") as parts_dir:
            parts = []
            for i, source in enumerate(sources):
                part = tmp if len(sources) == 1 else Path(parts_dir) / f"{i:06d}.rrd"
                rec = _recording(dataset, source)
                rec.save(part, default_blueprint=blueprint())
                frames += log_sequence(rec, source, bar.update)
                rec.flush()
                rec.disconnect()
                parts.append(part)
            if len(parts) > 1:
                _merge(parts, tmp)
        commit(tmp, out, sync=False)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        bar.close()
    return frames


def viewer_executable() -> str | None:
    """The ``rerun`` viewer that ships with rerun-sdk: on PATH, or beside this Python (a venv)."""
    beside = Path(sys.executable).with_name("rerun")
    return shutil.which("rerun") or (str(beside) if beside.is_file() else None)


def spawn_viewer(sources: list[Source], dataset: str, show_progress: bool | None = None) -> int:
    """Stream every source to a spawned Rerun viewer (one is started if none is listening)."""
    bar = progress(sum(s.frames for s in sources), f"view {dataset}", enabled=show_progress, unit="frame")
    frames = 0
    try:
        for source in sources:
            rec = _recording(dataset, source)
            try:
                rr.spawn(executable_path=viewer_executable(), default_blueprint=blueprint(), recording=rec)
                frames += log_sequence(rec, source, bar.update)
                rec.flush()
            except RuntimeError as e:  # no viewer, or it could not open a window (no display)
                first = str(e).strip().splitlines()[0]
                raise ViewError(f"the Rerun viewer failed ({first}); --save FILE.rrd writes a file "
                                "instead") from None
    finally:
        bar.close()
    return frames


def run_view(args: argparse.Namespace) -> int:
    sources = find_sources(args.path, args.run, args.sequence)
    dataset = Path(args.path).stem if Path(args.path).is_file() else Path(args.path).name
    enabled = False if args.no_progress else None
    if args.save is not None:
        frames = save_rrd(sources, args.save, dataset, enabled)
        print(f"wrote {args.save}: {len(sources)} recording(s), {frames} frames", file=sys.stderr)
    else:
        spawn_viewer(sources, dataset, enabled)
    return 0
