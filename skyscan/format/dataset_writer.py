"""Write a dataset folder so that a crash loses at most the sequences in flight.

Each finished sequence file is renamed into ``sequences/`` and then recorded, with its sha256, in
the journal ``.skyscan-journal.jsonl`` (flushed line by line, fsynced at most once a second, so a
power cut can also lose the last second's records, which resume rewrites). The manifest
``dataset.yaml`` is written last, after every sequence file has been flushed to disk, so a folder
without it is, by construction, incomplete (``validate`` says so). ``resume`` keeps the journalled sequences whose
checksums still verify and lets the caller write only the rest.

Nothing is deleted that is not provably skyscan's (:mod:`.folder`): ``overwrite`` removes only the
manifest, the journal, the sequence files they list and skyscan's own temporary files, and only from
a folder with a parseable skyscan manifest or journal; ``resume`` removes only temporary files.
"""

from __future__ import annotations

import fcntl
import json
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Literal

import yaml

from ..errors import DatasetExistsError, ManifestError, OutputError
from ..version import FORMAT_VERSION, __version__
from .atomic import fsync_dir, sha256_file, write_text
from .folder import JOURNAL_NAME, MANIFEST_NAME, SEQUENCES_DIR, TEMP_NAME, foreign_kind, \
    journal_is_ours, manifest_is_ours
from .manifest import Manifest, SequenceRecord, file_problem, save_manifest

Mode = Literal["new", "overwrite", "resume"]


@contextmanager
def exclusive(root: Path) -> Iterator[None]:
    """Hold an exclusive lock on the folder ``root`` (made if missing) while the block runs: two
    writers of one dataset folder, whatever their modes, would delete or rename each other's files.
    The lock is the folder's own (``flock`` on it), so it leaves nothing behind and dies with the
    process that held it."""
    root = Path(root)
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY)
    except FileExistsError:
        raise OutputError(f"{root}: is a file, not a folder; give the dataset folder to write") from None
    except OSError as e:
        raise OutputError(f"{e.filename or root}: cannot write the dataset there ({e.strerror or e})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputError(f"{root}: another skyscan process is writing this dataset folder; wait "
                              "for it to end (or stop it, then --resume)") from None
        yield
    finally:
        os.close(fd)  # releases the lock


#: What to do about a damaged journal line (only a torn last line is dropped on its own: a line
#: in the middle, or the first, which says which config the files were written from, is not guessed).
DAMAGED_JOURNAL = ("; the journal is damaged: delete that line to write its sequence again (not the "
                   "first line, which names the config), or pass --overwrite to start again")


class DatasetWriter:
    """Create (or resume) the dataset folder ``root``; run it under :func:`exclusive` (as
    ``generate_dataset`` does), so that no second writer acts on the folder meanwhile.

    Parameters
    ----------
    root : Path
    config_sha256 : str
        Identifies the resolved config; ``resume`` refuses a journal written from another one.
    mode : {"new", "overwrite", "resume"}
        ``new`` refuses a non-empty folder; ``overwrite`` clears a previous skyscan dataset (and
        refuses a folder that is not one); ``resume`` continues an interrupted run.
    sync_interval_s : float
        The journal is fsynced at most this often (s); 0 fsyncs every line. A process killed
        mid-run loses no journalled sequence either way; a power cut loses at most the lines of
        the last interval, which resume then writes again.
    """

    def __init__(self, root: Path, config_sha256: str, mode: Mode = "new", sync_interval_s: float = 1.0,
                 resumable: bool = True):
        self.root = Path(root)
        self.resumable = resumable
        self.sync_interval_s = sync_interval_s
        self._last_sync = -float("inf")
        self.config_sha256 = config_sha256
        self.seq_dir = self.root / SEQUENCES_DIR
        self.journal = self.root / JOURNAL_NAME
        self._done: dict[str, SequenceRecord] = {}
        if self.root.exists() and not self.root.is_dir():
            raise OutputError(f"{self.root}: is a file, not a folder; give the dataset folder to write")
        try:
            self._open(mode)
        except OSError as e:
            raise OutputError(f"{e.filename or self.root}: cannot write the dataset there "
                              f"({e.strerror or e})") from None

    def _open(self, mode: Mode) -> None:
        nonempty = self.root.is_dir() and any(self.root.iterdir())
        ours = nonempty and (manifest_is_ours(self.root) or journal_is_ours(self.root))
        stale: list[Path] = []
        if mode == "new" and nonempty:
            if ours:
                raise DatasetExistsError(f"{self.root}: holds a skyscan dataset; pass --overwrite to "
                                         "replace it" + (" or --resume to complete an interrupted run"
                                                         if self.resumable else ""))
            raise DatasetExistsError(f"{self.root}: output folder is not empty and not a skyscan "
                                     "dataset; choose an empty or new folder")
        if mode == "overwrite" and nonempty:
            if not ours:
                kind = foreign_kind(self.root)
                raise DatasetExistsError(
                    f"{self.root}: not a skyscan dataset folder (no {MANIFEST_NAME} with a "
                    f"format_version, no skyscan journal" + (f"; it looks like {kind}" if kind else "")
                    + "); refusing to delete its contents with --overwrite")
            stale = self._ours_to_replace()
        if mode == "resume":
            self._done = self._recover()
        self.seq_dir.mkdir(parents=True, exist_ok=True)
        if mode != "resume" or not self.journal.exists():
            # replaces any old journal whole; it lists the old files still to delete, so that the
            # folder stays provably ours, and they stay known, if this is interrupted
            lines = [{"config_sha256": self.config_sha256, "skyscan_version": __version__}]
            lines += [{"stale": p.relative_to(self.seq_dir).as_posix()} for p in stale
                      if p.is_relative_to(self.seq_dir)]
            write_text(self.journal, "".join(json.dumps(e) + "\n" for e in lines))
        for p in stale:
            p.unlink(missing_ok=True)
        if mode == "overwrite":
            for p in self.seq_dir.iterdir():
                if TEMP_NAME.fullmatch(p.name) and p.is_file():
                    p.unlink()

    def _ours_to_replace(self) -> list[Path]:
        """The manifest and the sequence files that the old manifest or journal lists."""
        names = set()
        manifest = self.root / MANIFEST_NAME
        if manifest_is_ours(self.root):
            doc = yaml.safe_load(manifest.read_text())
            names |= {s.get("file") for s in (doc.get("sequences") or []) if isinstance(s, dict)}
        if self.journal.is_file():
            for line in self.journal.read_text(errors="replace").splitlines():
                try:
                    entry = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(entry, dict):
                    names |= {entry.get("file"), entry.get("stale")}
        files = [self.seq_dir / n for n in sorted(n for n in names if isinstance(n, str))
                 if not file_problem(n)]
        # the manifest goes first: a crash part-way leaves an incomplete (journalled) folder
        return [manifest] + [p for p in files if p.is_file()]

    def _append(self, entry: dict) -> None:
        # every line reaches the kernel at once (a killed process loses nothing); the fsync that
        # makes it survive a power cut is batched, at most one per ``sync_interval_s``: a lost
        # line only means its sequence is written again on resume
        with open(self.journal, "a") as f:
            f.write(json.dumps(entry) + "\n")
            f.flush()
            now = time.monotonic()
            if now - self._last_sync >= self.sync_interval_s:
                os.fsync(f.fileno())
                self._last_sync = now

    def _recover(self) -> dict[str, SequenceRecord]:
        if (self.root / MANIFEST_NAME).exists():
            raise DatasetExistsError(f"{self.root}: already complete (it has {MANIFEST_NAME}); "
                                     "nothing to resume")
        if not self.journal.exists():
            if self.root.is_dir() and any(self.root.iterdir()):
                kind = foreign_kind(self.root)
                raise DatasetExistsError(f"{self.root}: no {JOURNAL_NAME}, so not an interrupted "
                                         f"skyscan run" + (f" (it looks like {kind})" if kind else "")
                                         + "; nothing to resume")
            return {}
        done: dict[str, SequenceRecord] = {}
        lines = self.journal.read_text(errors="replace").splitlines()
        for n, line in enumerate(lines):
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                if n == len(lines) - 1:  # a crash mid-append: drop the torn last line
                    break
                raise ManifestError(f"{self.journal}: line {n + 1} is not JSON{DAMAGED_JOURNAL}") from None
            if not isinstance(entry, dict):
                raise ManifestError(f"{self.journal}: line {n + 1} is not a JSON object{DAMAGED_JOURNAL}")
            if "stale" in entry:  # an old file an interrupted --overwrite had still to delete
                continue
            if "config_sha256" in entry:
                if entry["config_sha256"] != self.config_sha256:
                    raise DatasetExistsError(f"{self.root}: the interrupted run used another config "
                                             f"(sha256 {str(entry['config_sha256'])[:12]}…, now "
                                             f"{self.config_sha256[:12]}…); use --overwrite")
                continue
            try:
                rec = SequenceRecord(**entry)
            except TypeError:
                raise ManifestError(f"{self.journal}: line {n + 1} is not a sequence record "
                                    f"(keys {', '.join(map(str, entry))}){DAMAGED_JOURNAL}") from None
            path = self.seq_dir / rec.file
            if not file_problem(rec.file) and path.is_file() and sha256_file(path) == rec.sha256:
                done[rec.id] = rec
        # journalled files that fail their checksum are rewritten under the same name; only
        # skyscan's own temporary files are removed, nothing it cannot prove it wrote
        if self.seq_dir.is_dir():
            for p in self.seq_dir.iterdir():
                if TEMP_NAME.fullmatch(p.name) and p.is_file():
                    p.unlink()
        return done

    @property
    def completed(self) -> dict[str, SequenceRecord]:
        """Sequences already written and verified (from a resumed run, or this one)."""
        return dict(self._done)

    def discard(self, remove_root: bool) -> None:
        """Remove what a run that will not be resumed wrote (an import that failed, a new run that
        failed before finishing a sequence): the sequence files it journalled, the journal, then
        the sequences folder and, with ``remove_root``, the dataset folder, each only if empty;
        nothing else in them is touched. Not for a resumed run, whose earlier files it would take."""
        for rec in self._done.values():
            (self.seq_dir / rec.file).unlink(missing_ok=True)
        self.journal.unlink(missing_ok=True)
        for d in (self.seq_dir, *([self.root] if remove_root else [])):
            with suppress(OSError):  # not empty: keep it
                d.rmdir()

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
        # the sequence files were not fsynced one by one: flush them all before the manifest
        # (fsynced itself) can name them
        if hasattr(os, "sync"):
            os.sync()
        fsync_dir(self.seq_dir)
        save_manifest(self.root, manifest)
        self.journal.unlink(missing_ok=True)
        return manifest
