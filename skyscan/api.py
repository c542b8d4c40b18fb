"""The Python entry point: ``skyscan.open(path)`` and the dataset, sequence and frame objects.

A :class:`Dataset` is a list of :class:`Sequence` objects (``len``, iteration, ``ds[k]`` or
``ds["scene-00003"]``, ``ds.split("test")``); a :class:`Sequence` is a list of
:class:`skyscan.Frame` objects (``len``, iteration, ``seq[i]`` fetched straight from the file
through its frame index, ``seq.frames(start, stop)``). Opening a dataset reads only its manifest;
a sequence opens its file on first use and keeps it until closed. A dataset keeps at most
``max_open`` sequence files open (the least recently used is closed, and reopens on demand), and
closes all of them when it is closed or its ``with`` block ends.

Example
-------
>>> import skyscan
>>> with skyscan.open("data/tiny") as ds:                       # doctest: +SKIP
...     frame = ds[0][0]                                         # sequence 0, frame 0
...     xyz = frame.points_world()                               # float64 (N, 3), world frame
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import FormatError, ManifestError
from .format.index import IndexedSequenceReader
from .format.manifest import Manifest, missing_sequence
from .format.reader import Dataset as _FolderReader
from .frame import Frame, SequenceInfo

if TYPE_CHECKING:
    import pandas as pd

#: Sequence files a :class:`Dataset` keeps open at once.
MAX_OPEN = 16


class Sequence:
    """One sequence file: an ordered run of frames.

    Parameters
    ----------
    path : Path
        The ``.mcap`` file.
    sequence_id : str, optional
        Its id (default: the file stem).
    num_frames : int, optional
        Frames, when known from a manifest (so ``len`` opens nothing).
    on_open : callable(Sequence), optional
        Told when the file is opened (the owning dataset bounds how many stay open).
    missing : str, optional
        The error message should the file not exist.
    """

    def __init__(self, path: Path, sequence_id: str | None = None, num_frames: int | None = None,
                 on_open: Callable[["Sequence"], None] | None = None, missing: str | None = None):
        self.path = Path(path)
        self.id = sequence_id if sequence_id is not None else self.path.stem
        self._num_frames = num_frames
        self._on_open = on_open
        self._reader: IndexedSequenceReader | None = None
        self._missing = missing or f"{self.path}: no such file"

    def __repr__(self) -> str:
        return f"Sequence({self.id!r}, {len(self)} frames)"

    @property
    def reader(self) -> IndexedSequenceReader:
        """The open file (opened now if it is not)."""
        if self._reader is None:
            if not self.path.is_file():
                raise FormatError(self._missing)
            self._reader = IndexedSequenceReader(self.path)
            if self._num_frames is None:
                self._num_frames = self._reader.num_frames
            elif self._reader.num_frames != self._num_frames:
                n = self._reader.num_frames
                self._reader.close()
                self._reader = None
                raise ManifestError(f"{self.path}: {n} frames, the manifest says {self._num_frames}")
            if self._on_open is not None:
                self._on_open(self)
        return self._reader

    @property
    def is_open(self) -> bool:
        return self._reader is not None

    @property
    def info(self) -> SequenceInfo:
        """The file's ``skyscan`` metadata record."""
        return self.reader.info

    def __len__(self) -> int:
        if self._num_frames is None:
            return len(self.reader)
        return self._num_frames

    def __getitem__(self, i: int | slice) -> Frame | list[Frame]:
        """Frame ``i``, or a list of frames for a slice."""
        if isinstance(i, slice):
            return [self.reader[k] for k in range(*i.indices(len(self)))]
        return self.reader[i]

    def __iter__(self) -> Iterator[Frame]:
        """Every frame in time order, streamed a chunk at a time."""
        return iter(self.reader)

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Frames ``start`` to ``stop - 1`` (``stop`` None: to the end)."""
        return self.reader.frames(start, stop)

    def objects(self) -> Iterator[tuple[int, tuple]]:
        """(timestamp_ns, object labels) per frame, without decoding points."""
        return self.reader.iter_objects()

    def close(self) -> None:
        """Close the file; the sequence reopens it if used again."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __enter__(self) -> "Sequence":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Dataset:
    """A dataset folder: ``dataset.yaml`` plus one sequence file per sequence.

    Attributes
    ----------
    root : Path
    manifest : Manifest
    sequences : tuple of Sequence
        In manifest order.
    """

    def __init__(self, root: Path, max_open: int = MAX_OPEN):
        self._folder = _FolderReader(root)
        self.root = self._folder.root
        self.manifest: Manifest = self._folder.manifest
        self.max_open = max_open
        self._open: OrderedDict[str, Sequence] = OrderedDict()
        self.sequences: tuple[Sequence, ...] = tuple(
            Sequence(self._folder.path_of(s.id), s.id, s.frames, on_open=self._opened,
                     missing=missing_sequence(self.root, s.file))
            for s in self.manifest.sequences)
        self._by_id = {s.id: s for s in self.sequences}

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}, {len(self)} sequences, {self.num_frames} frames)"

    @property
    def name(self) -> str:
        return self.manifest.name

    @property
    def labelled(self) -> bool:
        """False for an imported recording (no ground truth)."""
        return self.manifest.labelled

    @property
    def num_frames(self) -> int:
        return sum(s.frames for s in self.manifest.sequences)

    @property
    def splits(self) -> dict[str, list[str]]:
        """Split name -> sequence ids."""
        return {k: list(v) for k, v in self.manifest.splits.items()}

    def split(self, name: str) -> tuple[Sequence, ...]:
        """The sequences of split ``name`` (``train``, ``test``)."""
        return tuple(self._by_id[s] for s in self._folder.split(name))

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, key: int | str) -> Sequence:
        """Sequence ``key``: a position, or a sequence id."""
        if isinstance(key, str):
            if key not in self._by_id:
                raise KeyError(f"{self.root}: no sequence {key!r}")
            return self._by_id[key]
        if isinstance(key, slice):
            return self.sequences[key]
        try:
            return self.sequences[key]
        except IndexError:
            raise IndexError(f"{self.root}: sequence {key} out of range ({len(self.sequences)} "
                             "sequences)") from None
        except TypeError:
            raise TypeError(f"sequence key must be an id (str) or a position (int), got "
                            f"{type(key).__name__}") from None

    def __iter__(self) -> Iterator[Sequence]:
        """The sequences in order; each one's file is closed when the loop moves past it."""
        for seq in self.sequences:
            was_open = seq.is_open
            yield seq
            if not was_open:
                self._close(seq)

    def frames(self) -> Iterator[tuple[Sequence, Frame]]:
        """(sequence, frame) for every frame of the dataset, streamed."""
        for seq in self:
            for frame in seq:
                yield seq, frame

    def labels(self) -> "pd.DataFrame":
        """One row per object and frame; see :func:`skyscan.labels.labels_table`."""
        from .labels import labels_table

        return labels_table(self)

    def summary(self, min_points: int = 5) -> "pd.DataFrame":
        """Per class: tracks, labels, visible, scanned, points; see :func:`skyscan.labels.summary_table`."""
        from .labels import summary_table

        return summary_table(self.labels(), min_points)

    def verify_checksums(self) -> None:
        """Raise :class:`skyscan.errors.ChecksumError` for the first file whose sha256 differs."""
        self._folder.verify_checksums()

    def _opened(self, seq: Sequence) -> None:
        self._open[seq.id] = seq
        self._open.move_to_end(seq.id)
        while len(self._open) > self.max_open:
            _, oldest = self._open.popitem(last=False)
            oldest.close()

    def _close(self, seq: Sequence) -> None:
        self._open.pop(seq.id, None)
        seq.close()

    def close(self) -> None:
        """Close every open sequence file."""
        for seq in list(self._open.values()):
            self._close(seq)

    def __enter__(self) -> "Dataset":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open(path: str | Path, max_open: int = MAX_OPEN) -> Dataset | Sequence:  # noqa: A001
    """Open a dataset folder (a :class:`Dataset`) or a single sequence file (a :class:`Sequence`).

    Parameters
    ----------
    path : str or Path
        A folder with ``dataset.yaml``, or one ``.mcap`` sequence file.
    max_open : int
        Sequence files a dataset keeps open at once.

    Raises
    ------
    skyscan.errors.FormatError
        (or a subclass) naming the file: no such path, not a dataset, not MCAP, truncated, another
        format major version.
    """
    path = Path(path)
    if path.is_file() and path.suffix == ".mcap":
        seq = Sequence(path)
        len(seq)  # opens the file: a foreign or truncated one fails here, not at first use
        return seq
    return Dataset(path, max_open=max_open)
