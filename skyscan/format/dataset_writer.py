"""Write a dataset folder so that a crash loses at most the sequence in flight.

Each finished sequence file is renamed into ``sequences/`` and then recorded, with its sha256, in
the journal ``.skyscan-journal.jsonl``. The manifest ``dataset.yaml`` is written last, so a folder
without it is, by construction, incomplete (``validate`` says so). ``resume`` keeps the journalled
sequences whose checksums still verify and lets the caller write only the rest.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Literal

from ..errors import DatasetExistsError, ManifestError
from ..version import FORMAT_VERSION, __version__
from .atomic import sha256_file
from .manifest import MANIFEST_NAME, SEQUENCES_DIR, Manifest, save_manifest
from .writer import SequenceRecord

JOURNAL_NAME = ".skyscan-journal.jsonl"

Mode = Literal["new", "overwrite", "resume"]


class DatasetWriter:
    """Create (or resume) the dataset folder ``root``.

    Parameters
    ----------
    root : Path
    config_sha256 : str
        Identifies the resolved config; ``resume`` refuses a journal written from another one.
    mode : {"new", "overwrite", "resume"}
        ``new`` refuses a non-empty folder; ``overwrite`` clears a previous skyscan dataset (and
        refuses a folder that is not one); ``resume`` continues an interrupted run.
    """

    def __init__(self, root: Path, config_sha256: str, mode: Mode = "new"):
        self.root = Path(root)
        self.config_sha256 = config_sha256
        self.seq_dir = self.root / SEQUENCES_DIR
        self.journal = self.root / JOURNAL_NAME
        self._done: dict[str, SequenceRecord] = {}
        looks_like_dataset = any((self.root / n).exists() for n in (MANIFEST_NAME, JOURNAL_NAME,
                                                                     SEQUENCES_DIR))
        nonempty = self.root.is_dir() and any(self.root.iterdir())
        if mode == "new" and nonempty:
            raise DatasetExistsError(f"{self.root}: output folder is not empty; pass --overwrite to "
                                     "replace it or --resume to complete an interrupted run")
        if mode == "overwrite" and nonempty:
            if not looks_like_dataset:
                raise DatasetExistsError(f"{self.root}: not a skyscan dataset folder; refusing to "
                                         "delete its contents with --overwrite")
            for name in (MANIFEST_NAME, JOURNAL_NAME):
                (self.root / name).unlink(missing_ok=True)
            shutil.rmtree(self.seq_dir, ignore_errors=True)
        if mode == "resume":
            self._done = self._recover()
        self.seq_dir.mkdir(parents=True, exist_ok=True)
        if mode != "resume" or not self.journal.exists():
            self._append({"config_sha256": config_sha256, "skyscan_version": __version__})

    def _append(self, entry: dict) -> None:
        with open(self.journal, "a") as f:
            f.write(json.dumps(entry) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def _recover(self) -> dict[str, SequenceRecord]:
        if (self.root / MANIFEST_NAME).exists():
            raise DatasetExistsError(f"{self.root}: already complete (it has {MANIFEST_NAME}); "
                                     "nothing to resume")
        if not self.journal.exists():
            if self.root.is_dir() and any(self.root.iterdir()):
                raise DatasetExistsError(f"{self.root}: no {JOURNAL_NAME}, so not an interrupted "
                                         "skyscan run; use --overwrite")
            return {}
        done: dict[str, SequenceRecord] = {}
        lines = self.journal.read_text().splitlines()
        for n, line in enumerate(lines):
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                if n == len(lines) - 1:  # a crash mid-append: drop the torn last line
                    break
                raise ManifestError(f"{self.journal}: line {n + 1} is not JSON") from None
            if "config_sha256" in entry:
                if entry["config_sha256"] != self.config_sha256:
                    raise DatasetExistsError(f"{self.root}: the interrupted run used another config "
                                             f"(sha256 {entry['config_sha256'][:12]}…, now "
                                             f"{self.config_sha256[:12]}…); use --overwrite")
                continue
            rec = SequenceRecord(**entry)
            path = self.seq_dir / rec.file
            if path.is_file() and sha256_file(path) == rec.sha256:
                done[rec.id] = rec
        # anything else in sequences/ (unjournalled, torn or failed checksums) is redone
        if self.seq_dir.is_dir():
            keep = {r.file for r in done.values()}
            for p in self.seq_dir.iterdir():
                if p.name not in keep:
                    p.unlink()
        return done

    @property
    def completed(self) -> dict[str, SequenceRecord]:
        """Sequences already written and verified (from a resumed run, or this one)."""
        return dict(self._done)

    def sequence_path(self, sequence_id: str) -> Path:
        return self.seq_dir / f"{sequence_id}.mcap"

    def add(self, record: SequenceRecord) -> None:
        """Journal a sequence file that has been written and renamed into place."""
        self._append({"id": record.id, "file": record.file, "frames": record.frames,
                      "points": record.points, "sha256": record.sha256})
        self._done[record.id] = record

    def finish(self, *, name: str, dataset_version: str, seed: int, preset: str, config: dict,
               order: list[str], splits: dict[str, list[str]], labelled: bool = True,
               licence: str = "", datasheet: dict[str, str] | None = None) -> Manifest:
        """Write ``dataset.yaml`` listing the sequences in ``order``; every one must be done."""
        missing = [s for s in order if s not in self._done]
        if missing:
            raise ManifestError(f"{self.root}: cannot finish, {len(missing)} sequence(s) not written "
                                f"(first: {missing[0]})")
        manifest = Manifest(name=name, dataset_version=dataset_version, format_version=FORMAT_VERSION,
                            skyscan_version=__version__, seed=seed, preset=preset, config=config,
                            splits=splits, sequences=tuple(self._done[s] for s in order),
                            labelled=labelled, licence=licence, datasheet=dict(datasheet or {}))
        save_manifest(self.root, manifest)
        self.journal.unlink(missing_ok=True)
        return manifest
