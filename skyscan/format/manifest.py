"""``dataset.yaml``: the manifest of a dataset folder, and the format-version check."""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from pathlib import Path, PurePosixPath
from typing import Any

import yaml

from ..errors import FormatVersionError, ManifestError
from ..version import FORMAT_VERSION, major
from .atomic import write_text
from .folder import MANIFEST_NAME, SEQUENCES_DIR, missing_manifest

# libyaml where PyYAML was built with it: a 100 000-sequence manifest loads ~6x faster
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_SHA256 = re.compile(r"[0-9a-f]{64}")


@dataclass(frozen=True)
class SequenceRecord:
    """What the manifest keeps of one written sequence file.

    Attributes
    ----------
    id : str
    file : str
        Path of the file relative to ``sequences/`` (inside it: never absolute, no ``..``).
    frames, points : int
    sha256 : str
        Hex digest of the file's bytes.
    """

    id: str
    file: str
    frames: int
    points: int
    sha256: str


def missing_sequence(root: Path, file: str) -> str:
    """The problem of a manifest entry whose file is not there."""
    return f"{Path(root) / MANIFEST_NAME}: names {SEQUENCES_DIR}/{file}, which does not exist"


def check_format_version(found: str, where: str) -> None:
    """Accept ``found`` if it has this reader's major version; else one clear error naming both."""
    try:
        ok = major(found) == major(FORMAT_VERSION)
    except ValueError:
        raise FormatVersionError(f"{where}: format_version {found!r} is not a semantic version") from None
    if not ok:
        raise FormatVersionError(
            f"{where}: format_version {found} is not readable by this skyscan, which reads format "
            f"{FORMAT_VERSION} (major {major(FORMAT_VERSION)}); use a skyscan release for format "
            f"{major(found)}.x"
        )


@dataclass(frozen=True)
class Manifest:
    """The contents of ``dataset.yaml``.

    Attributes
    ----------
    name, dataset_version : str
        The dataset's name and its own version (bumped when the generator's output changes).
    format_version, skyscan_version : str
    seed : int
        Root seed; per-sequence seeds are spawned from it.
    preset : str
        The preset the config was resolved from ("" when none).
    config : dict
        The resolved config, as written to every file's ``config.yaml`` attachment.
    splits : dict of str to list of str
        Split name (``train``, ``test``) -> sequence ids.
    sequences : tuple of SequenceRecord
        Every sequence: id, file under ``sequences/``, frames, points, sha256.
    labelled : bool
        False for an imported recording: every ``instance`` and ``class_id`` is 0, no objects.
    licence : str
        SPDX identifier of the data's licence ("" when unstated, as in manifests before it).
    datasheet : dict of str to str
        What the data is, how it was made, its known limits.
    """

    name: str
    dataset_version: str
    format_version: str
    skyscan_version: str
    seed: int
    preset: str
    config: dict
    splits: dict[str, list[str]] = field(default_factory=dict)
    sequences: tuple[SequenceRecord, ...] = ()
    labelled: bool = True
    licence: str = ""
    datasheet: dict[str, str] = field(default_factory=dict)

    def to_yaml(self) -> str:
        # shallow: the fields are plain values, dicts and lists already, and asdict's deep copy
        # of a large dataset's records cost as much as emitting them
        doc = {f.name: getattr(self, f.name) for f in fields(self)}
        doc["sequences"] = [vars(s).copy() for s in self.sequences]
        return yaml.dump(doc, Dumper=_Dumper, sort_keys=False)


_REQUIRED = ("name", "dataset_version", "format_version", "skyscan_version", "seed", "preset",
             "config", "splits", "sequences")
_SEQ_KEYS = ("id", "file", "frames", "points", "sha256")


def save_manifest(root: Path, manifest: Manifest) -> Path:
    """Write ``root/dataset.yaml`` atomically."""
    path = Path(root) / MANIFEST_NAME
    write_text(path, manifest.to_yaml())
    return path


def file_problem(file: str) -> str | None:
    """Why a manifest ``file`` entry would point outside ``sequences/`` (None if it does not)."""
    p = PurePosixPath(file)
    if not file or p.is_absolute() or "\\" in file or ".." in p.parts or p == PurePosixPath("."):
        return f"file {file!r} must be a relative path inside {SEQUENCES_DIR}/ (no '..', not absolute)"
    return None


def _want(value: Any, kind: type, where: str, path: Path, *, minimum: int | None = None) -> Any:
    """``value`` if it is a ``kind`` (and at least ``minimum``), else one error naming ``where``."""
    names = {str: "a string", int: "an integer", dict: "a mapping", list: "a list", bool: "true or false"}
    if kind is int and isinstance(value, bool) or not isinstance(value, kind):
        raise ManifestError(f"{path}: {where} must be {names[kind]}, got {type(value).__name__} "
                            f"{value!r}")
    if minimum is not None and value < minimum:
        raise ManifestError(f"{path}: {where} must be >= {minimum}, got {value!r}")
    return value


def _text(value: Any, where: str, path: Path) -> str:
    """A string field; a bare YAML number (``dataset_version: 1``) is taken as its text."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return str(value)
    return _want(value, str, where, path)


def _sequence(i: int, s: Any, path: Path) -> SequenceRecord:
    where = f"sequences[{i}]"
    if not isinstance(s, dict) or any(k not in s for k in _SEQ_KEYS):
        raise ManifestError(f"{path}: {where} must be a mapping with keys {', '.join(_SEQ_KEYS)}")
    file = _want(s["file"], str, f"{where}.file", path)
    problem = file_problem(file)
    if problem:
        raise ManifestError(f"{path}: {where}.{problem}")
    sha = _want(s["sha256"], str, f"{where}.sha256", path)
    if not _SHA256.fullmatch(sha):
        raise ManifestError(f"{path}: {where}.sha256 must be 64 lowercase hex digits, got {sha!r}")
    return SequenceRecord(id=_want(s["id"], str, f"{where}.id", path), file=file,
                          frames=_want(s["frames"], int, f"{where}.frames", path, minimum=0),
                          points=_want(s["points"], int, f"{where}.points", path, minimum=0),
                          sha256=sha)


def read_manifest_doc(path: Path) -> dict:
    """The top-level mapping of a manifest file, or a :class:`ManifestError` naming the file."""
    try:
        doc = yaml.load(path.read_text(), Loader=_Loader)
    except yaml.YAMLError as e:
        raise ManifestError(f"{path}: not valid YAML ({' '.join(str(e).split())})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ManifestError(f"{path}: cannot be read ({getattr(e, 'strerror', None) or e})") from None
    if not isinstance(doc, dict):
        raise ManifestError(f"{path}: expected a mapping at the top level")
    return doc


def load_manifest(root: Path) -> Manifest:
    """Read and check ``root/dataset.yaml``; a :class:`ManifestError` names the field at fault.

    Every field is type-checked, every ``file`` must lie inside ``sequences/``, ids and files are
    unique, and the splits name only listed sequences.
    """
    root = Path(root)
    path = root / MANIFEST_NAME
    if root.is_file():
        raise ManifestError(f"{root}: is a file; give the dataset folder that holds {MANIFEST_NAME}")
    if not root.is_dir():
        raise ManifestError(f"{root}: no such dataset folder")
    if not path.is_file():
        raise ManifestError(missing_manifest(root))
    doc = read_manifest_doc(path)
    if "format_version" in doc:
        check_format_version(str(doc["format_version"]), str(path))
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise ManifestError(f"{path}: missing keys {', '.join(missing)}")
    seqs = [_sequence(i, s, path) for i, s in enumerate(_want(doc["sequences"] or [], list,
                                                              "sequences", path))]
    for what in ("id", "file"):
        values = [getattr(s, what) for s in seqs]
        if len(set(values)) != len(values):
            dup = next(v for v in values if values.count(v) > 1)
            raise ManifestError(f"{path}: sequence {what} {dup!r} is listed twice")
    ids = {s.id for s in seqs}
    splits = {}
    for name, members in _want(doc["splits"] or {}, dict, "splits", path).items():
        members = _want(members or [], list, f"splits.{name}", path)
        for m in members:
            _want(m, str, f"splits.{name} entries", path)
        unknown = set(members) - ids
        if unknown:
            raise ManifestError(f"{path}: split {name!r} names unknown sequences "
                                f"{', '.join(sorted(unknown)[:5])}")
        splits[str(name)] = list(members)
    return Manifest(
        name=_text(doc["name"], "name", path),
        dataset_version=_text(doc["dataset_version"], "dataset_version", path),
        format_version=str(doc["format_version"]),
        skyscan_version=_text(doc["skyscan_version"], "skyscan_version", path),
        seed=_want(doc["seed"], int, "seed", path, minimum=0),
        preset=_text(doc["preset"] if doc["preset"] is not None else "", "preset", path),
        config=_want(doc["config"] or {}, dict, "config", path),
        splits=splits, sequences=tuple(seqs),
        labelled=_want(doc.get("labelled", True), bool, "labelled", path),
        licence=_text(doc.get("licence") or "", "licence", path),
        datasheet={str(k): str(v) for k, v in
                   _want(doc.get("datasheet") or {}, dict, "datasheet", path).items()},
    )
