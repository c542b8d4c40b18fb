"""``skyscan run``: fit a method, run it over test sequences, write a run folder.

A run folder holds::

    run.yaml                     what ran on what: method, version, params, datasets, seeds, host
    predictions/<sequence>.mcap  the method's results per frame (skyscan.format.predictions)
    timings.csv                  wall time per frame and per stage, s

``run.yaml`` is written last, so a folder without it is an interrupted run, never mistaken for a
finished one.

The orchestration reads like the protocol: build the method, fit it on the training sequences, then
for every test sequence ``reset`` and ``step`` through its frames, timing each step.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import socket
import subprocess
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from skyscan.errors import SkyscanError
from skyscan.format import Dataset
from skyscan.format.atomic import write_text
from skyscan.format.predictions import PREDICTIONS_DIR, PredictionsInfo, PredictionsWriter
from skyscan.frame import Frame
from skyscan.registry import methods as registry
from skyscan.results import FrameResult
from skyscan.version import FORMAT_VERSION, __version__

from .checks import file_above
from .fit_cache import fit_key, load_fitted, save_fitted
from .numerics import numeric_platform
from .plain import plain
from .progress import progress

RUN_FILE = "run.yaml"
TIMINGS_FILE = "timings.csv"
#: What a run folder may hold; only these are cleared when a run is redone.
RUN_ENTRIES = (RUN_FILE, TIMINGS_FILE, PREDICTIONS_DIR, "metrics.json", "tables", "job.json")


class RunError(SkyscanError):
    """A method failed or broke its output contract; the message names method, sequence and frame."""


class RunExistsError(SkyscanError):
    """The run folder holds something that is not a skyscan run."""


@dataclass(frozen=True)
class RunSpec:
    """One run: a method, what it learns from, what it is tested on.

    Attributes
    ----------
    method : str
        Registered method name.
    dataset : Path
        The test dataset.
    out : Path
        The run folder.
    params : dict
        Constructor parameters (on top of the method's defaults).
    seed : int, optional
        Given to the method as its ``seed`` parameter, when it has one.
    test_sequences : tuple of str, optional
        Default: the test dataset's ``test`` split.
    train_dataset : Path, optional
        Default: the test dataset.
    train_sequences : tuple of str, optional
        Default: the training dataset's ``train`` split (none if it has no such split).
    protocol : dict
        Recorded in ``run.yaml`` for evaluation (e.g. the suite's match threshold).
    fit_cache : Path, optional
        A folder of fitted methods (pickles) keyed by method, parameters, seed and training data, so
        a suite fits a method once for the tasks that train it alike. Only skyscan writes it.
    """

    method: str
    dataset: Path
    out: Path
    params: dict = field(default_factory=dict)
    seed: int | None = None
    test_sequences: tuple[str, ...] | None = None
    train_dataset: Path | None = None
    train_sequences: tuple[str, ...] | None = None
    protocol: dict = field(default_factory=dict)
    fit_cache: Path | None = None


class SequenceFrames:
    """The frames of some sequences of a dataset, re-iterable (``fit`` may pass over them twice)."""

    def __init__(self, dataset: Dataset, sequence_ids: Sequence[str]):
        self.dataset = dataset
        self.sequence_ids = list(sequence_ids)

    def __iter__(self) -> Iterator[Frame]:
        for sid in self.sequence_ids:
            yield from self.dataset.frames(sid)

    def __len__(self) -> int:
        frames = {s.id: s.frames for s in self.dataset.manifest.sequences}
        return sum(frames[s] for s in self.sequence_ids)


def dataset_sha256(ds: Dataset) -> str:
    """A content hash of a dataset: sha256 over its sequences' ids and sha256s, in manifest order."""
    h = hashlib.sha256()
    for s in ds.manifest.sequences:
        h.update(f"{s.id} {s.sha256}\n".encode())
    return h.hexdigest()


def dataset_record(ds: Dataset) -> dict:
    m = ds.manifest
    return {"path": str(ds.root.resolve()), "name": m.name, "dataset_version": m.dataset_version,
            "format_version": m.format_version, "preset": m.preset, "seed": m.seed,
            "sha256": dataset_sha256(ds)}


def host_record() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"hostname": socket.gethostname(), "platform": platform.platform(),
            "python": platform.python_version(), "cpu": cpu, "cpu_count": os.cpu_count(),
            "numpy": np.__version__, "numeric_platform": numeric_platform()}


def code_record() -> dict:
    """The skyscan source the run used: the git commit of a source checkout (and whether it had
    uncommitted changes), or None for an installed release."""
    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return {"git_commit": None, "dirty": None}
    if commit.returncode != 0:
        return {"git_commit": None, "dirty": None}
    return {"git_commit": commit.stdout.strip(), "dirty": bool(dirty.stdout.strip())}


def method_version(factory: Any) -> str:
    """The version of the distribution that provides ``factory`` (skyscan's for built-ins)."""
    top = getattr(factory, "__module__", "").split(".")[0]
    for dist in metadata.packages_distributions().get(top, []):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return "unknown"


def build_method(name: str, params: dict, seed: int | None) -> Any:
    """The registered method ``name`` with ``params``, and ``seed`` where it takes one (a parameter
    it does not take is the registry's one-line error)."""
    method = registry.create(name, **params)
    if seed is not None and "seed" in method.get_params() and "seed" not in params:
        method = registry.create(name, **{**params, "seed": seed})
    return method


def check_result(result: Any, frame: Frame, where: str) -> FrameResult:
    if not isinstance(result, FrameResult):
        raise RunError(f"{where}: step returned {type(result).__name__}, not a FrameResult")
    if result.timestamp_ns != frame.timestamp_ns:
        raise RunError(f"{where}: result timestamp {result.timestamp_ns} is not the frame's "
                       f"{frame.timestamp_ns}")
    if len(result.clusters) != len(frame.points):
        raise RunError(f"{where}: {len(result.clusters)} cluster ids for {len(frame.points)} points")
    return result


def check_run_folder(out: Path) -> None:
    """Refuse an ``out`` that is not a run folder (a file, or a folder holding anything else)."""
    if not out.exists():
        blocking = file_above(out)  # checked before the fit, not when the predictions are written
        if blocking is not None:
            raise RunExistsError(f"{out}: {blocking} is a file, not a folder")
        return
    if not out.is_dir():
        raise RunExistsError(f"{out}: is a file, not a run folder")
    foreign = [p.name for p in out.iterdir() if p.name not in RUN_ENTRIES and not p.name.startswith(".")]
    if foreign:
        raise RunExistsError(f"{out}: holds {', '.join(sorted(foreign)[:3])}, which is not part of a "
                             "skyscan run; refusing to overwrite it")


def clear_run(out: Path) -> None:
    """Remove a previous (or interrupted) run in ``out``; refuse a folder that is not one."""
    check_run_folder(out)
    if not out.exists():
        return
    for name in RUN_ENTRIES:
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()


def check_sequences(ds: Dataset, ids: list[str], role: str) -> None:
    """:class:`RunError` before any work for a sequence the dataset lacks or one asked for twice
    (its predictions would be written twice and scored twice)."""
    known = set(ds.sequence_ids)
    unknown = [s for s in ids if s not in known]
    if unknown:
        raise RunError(f"{ds.root}: no {role} sequence {', '.join(map(repr, unknown[:3]))} in the manifest"
                       + (f" (and {len(unknown) - 3} more)" if len(unknown) > 3 else ""))
    twice = sorted(s for s, n in Counter(ids).items() if n > 1)
    if twice:
        raise RunError(f"{ds.root}: {role} sequence {', '.join(map(repr, twice[:3]))} given twice")


def nothing_to_fit_on(train_ds: Dataset, train_ids: list[str]) -> str:
    """Why a failed fit had nothing to learn from, as a hint to append to its error ('' if it had):
    an unlabelled training dataset (an imported recording) or no training sequences."""
    if not train_ds.manifest.labelled:
        return (f" ({train_ds.root} is unlabelled, an imported recording, so there was nothing to fit "
                "on: fit on a labelled dataset with --train-dataset)")
    if not train_ids:
        return (f" ({train_ds.root} has no train split, so there was nothing to fit on: fit on a "
                "dataset with one, --train-dataset)")
    return ""


def run_method(spec: RunSpec, show_progress: bool | None = False) -> dict:
    """Fit and run ``spec.method``; write the run folder ``spec.out`` and return its ``run.yaml``."""
    test_ds = Dataset(spec.dataset)
    train_ds = Dataset(spec.train_dataset) if spec.train_dataset else test_ds
    test_ids = list(spec.test_sequences) if spec.test_sequences is not None else test_ds.split("test")
    if spec.train_sequences is not None:
        train_ids = list(spec.train_sequences)
    else:
        train_ids = train_ds.split("train") if "train" in train_ds.manifest.splits else []
    check_sequences(test_ds, test_ids, "test")
    check_sequences(train_ds, train_ids, "train")
    out = Path(spec.out)
    # refused now, cleared only once the method is built and fitted: a bad parameter or a failed
    # fit leaves an earlier run in ``out`` as it was
    check_run_folder(out)
    started = datetime.now(timezone.utc)
    reg = registry.get(spec.method)

    # 1. build and fit (or take the same fit from the cache)
    method = build_method(spec.method, dict(spec.params), spec.seed)
    key = fit_key(spec.method, method.get_params(), dataset_sha256(train_ds), train_ids)
    t0 = time.perf_counter()
    cached = load_fitted(spec.fit_cache, key)
    if cached is not None:
        method = cached
    else:
        try:
            method.fit(SequenceFrames(train_ds, train_ids))
        except Exception as e:
            hint = nothing_to_fit_on(train_ds, train_ids)
            if isinstance(e, SkyscanError) and not hint:
                raise
            what = str(e) if isinstance(e, SkyscanError) else f"{spec.method}: fit failed: {type(e).__name__}: {e}"
            raise RunError(what + hint) from e
        save_fitted(spec.fit_cache, key, method)
    fit_s = time.perf_counter() - t0
    clear_run(out)
    (out / PREDICTIONS_DIR).mkdir(parents=True, exist_ok=True)

    # 2. every test sequence, frame by frame
    rows: list[dict] = []
    total = sum(s.frames for s in test_ds.manifest.sequences if s.id in set(test_ids))
    bar = progress(total, f"run {spec.method}", enabled=show_progress)
    bar.unit = "frame"
    try:
        for sid in test_ids:
            method.reset()
            info = PredictionsInfo(sequence_id=sid, method=spec.method)
            with PredictionsWriter(out / PREDICTIONS_DIR / f"{sid}.mcap", info) as w:
                for i, frame in enumerate(test_ds.frames(sid)):
                    where = f"{spec.method} on {sid} frame {i}"
                    t1 = time.perf_counter()
                    try:
                        result = method.step(frame)
                    except SkyscanError:
                        raise
                    except Exception as e:
                        raise RunError(f"{where}: step failed: {type(e).__name__}: {e}") from e
                    dt = time.perf_counter() - t1
                    w.write(check_result(result, frame, where))
                    rows.append({"sequence": sid, "frame": i, "timestamp_ns": frame.timestamp_ns,
                                 "frame_s": dt, **{f"{k}_s": float(v) for k, v in result.timings.items()}})
                    bar.update(1)
    finally:
        bar.close()

    # 3. timings, then run.yaml last
    table = pd.DataFrame(rows, columns=None if rows else ["sequence", "frame", "timestamp_ns", "frame_s"])
    stage_cols = sorted(c for c in table.columns if c.endswith("_s") and c != "frame_s")
    table[stage_cols] = table[stage_cols].fillna(0.0)
    write_text(out / TIMINGS_FILE, table[["sequence", "frame", "timestamp_ns", "frame_s", *stage_cols]]
               .to_csv(index=False))
    record = {
        "run_format": 1,
        "method": {"name": spec.method, "version": method_version(reg.factory), "source": reg.source,
                   "params": plain(method.get_params()),
                   "tracker": getattr(method, "tracker", False) is True},
        "dataset": {**dataset_record(test_ds), "sequences": test_ids},
        "train": {**dataset_record(train_ds), "sequences": train_ids, "fit_s": round(fit_s, 3),
                  "fit_key": key, "fit_cached": cached is not None},
        "seeds": {"method": spec.seed, "dataset": test_ds.manifest.seed,
                  "train_dataset": train_ds.manifest.seed},
        "protocol": plain(spec.protocol),
        "skyscan_version": __version__, "format_version": FORMAT_VERSION, "code": code_record(),
        "host": host_record(),
        "load_avg_1m": round(os.getloadavg()[0], 2),  # a shared machine's timings need this beside them
        "started": started.isoformat(timespec="seconds"),
        "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "frames": len(rows),
    }
    write_text(out / RUN_FILE, yaml.safe_dump(record, sort_keys=False))
    return record


def read_run_record(run_dir: Path) -> dict:
    """``run.yaml`` as it stands (a mapping; empty if it holds none); a clear error for a missing
    folder or file, or one that is not YAML. :func:`load_run` also checks it is skyscan's."""
    path = Path(run_dir) / RUN_FILE
    if not Path(run_dir).is_dir():
        raise RunError(f"{run_dir}: no such run folder")
    if not path.is_file():
        raise RunError(f"{path}: missing; {run_dir} is not a finished run (rerun 'skyscan run')")
    try:
        doc = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise RunError(f"{path}: not valid YAML ({' '.join(str(e).split())})") from None
    return doc if isinstance(doc, dict) else {}


def dataset_mismatch(ds: Dataset, run: dict, run_dir: Path) -> str | None:
    """Why ``ds`` is not the dataset that the run record ``run`` ran on; None if it is, or if the
    record names no dataset sha256."""
    want = run.get("dataset", {}).get("sha256") if isinstance(run.get("dataset"), dict) else None
    got = dataset_sha256(ds)
    if want is None or str(want) == got:
        return None
    return (f"{ds.root}: is not the dataset {run_dir} ran on (sha256 {got[:12]}…, the run says "
            f"{str(want)[:12]}…)")


#: The parts of ``run.yaml`` that evaluation reads, and their fields.
RECORD_FIELDS = {"method": ("name", "params"),
                 "dataset": ("path", "name", "dataset_version", "sha256", "seed", "sequences"),
                 "train": ("name", "dataset_version", "sha256", "seed", "sequences")}


def load_run(run_dir: Path) -> dict:
    """``run.yaml`` of a finished run; a clear error for an unfinished or foreign folder."""
    doc = read_run_record(run_dir)
    path = Path(run_dir) / RUN_FILE
    if "method" not in doc or "dataset" not in doc:
        raise RunError(f"{path}: not a skyscan run record (no method or dataset)")
    for key, fields in RECORD_FIELDS.items():  # what evaluate reads: damage is one line, not a KeyError
        part = doc.get(key)
        missing = [f for f in fields if not isinstance(part, dict) or f not in part]
        if missing or (key != "method" and not isinstance(part.get("sequences"), list)):
            what = f"{key}.{missing[0]}" if missing else f"{key}.sequences (a list)"
            raise RunError(f"{path}: damaged or edited run record: no {what}; rerun 'skyscan run'")
    return doc
