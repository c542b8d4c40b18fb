"""``dataset.yaml``: the manifest of a dataset folder, and the format-version check."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from ..errors import FormatVersionError, ManifestError
from ..version import FORMAT_VERSION, major
from .atomic import write_text
from .writer import SequenceRecord

MANIFEST_NAME = "dataset.yaml"
SEQUENCES_DIR = "sequences"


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
        doc = asdict(self)
        doc["sequences"] = [asdict(s) for s in self.sequences]
        return yaml.safe_dump(doc, sort_keys=False)


_REQUIRED = ("name", "dataset_version", "format_version", "skyscan_version", "seed", "preset",
             "config", "splits", "sequences")
_SEQ_KEYS = ("id", "file", "frames", "points", "sha256")


def save_manifest(root: Path, manifest: Manifest) -> Path:
    """Write ``root/dataset.yaml`` atomically."""
    path = Path(root) / MANIFEST_NAME
    write_text(path, manifest.to_yaml())
    return path


def load_manifest(root: Path) -> Manifest:
    """Read and check ``root/dataset.yaml``; a :class:`ManifestError` names what is wrong."""
    root = Path(root)
    path = root / MANIFEST_NAME
    if root.is_file():
        raise ManifestError(f"{root}: is a file; give the dataset folder that holds {MANIFEST_NAME}")
    if not root.is_dir():
        raise ManifestError(f"{root}: no such dataset folder")
    if not path.is_file():
        raise ManifestError(f"{path}: missing; {root} is not a complete skyscan dataset "
                            "(an interrupted generate leaves no manifest; rerun it with --resume)")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ManifestError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(doc, dict):
        raise ManifestError(f"{path}: expected a mapping at the top level")
    if "format_version" in doc:
        check_format_version(str(doc["format_version"]), str(path))
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise ManifestError(f"{path}: missing keys {', '.join(missing)}")
    seqs = []
    for i, s in enumerate(doc["sequences"] or []):
        if not isinstance(s, dict) or any(k not in s for k in _SEQ_KEYS):
            raise ManifestError(f"{path}: sequences[{i}] must have keys {', '.join(_SEQ_KEYS)}")
        seqs.append(SequenceRecord(id=str(s["id"]), file=str(s["file"]), frames=int(s["frames"]),
                                   points=int(s["points"]), sha256=str(s["sha256"])))
    ids = [s.id for s in seqs]
    if len(set(ids)) != len(ids):
        raise ManifestError(f"{path}: duplicate sequence ids")
    for split, members in (doc["splits"] or {}).items():
        unknown = set(members) - set(ids)
        if unknown:
            raise ManifestError(f"{path}: split {split!r} names unknown sequences "
                                f"{', '.join(sorted(unknown)[:5])}")
    return Manifest(
        name=str(doc["name"]), dataset_version=str(doc["dataset_version"]),
        format_version=str(doc["format_version"]), skyscan_version=str(doc["skyscan_version"]),
        seed=int(doc["seed"]), preset=str(doc["preset"]), config=doc["config"] or {},
        splits={k: list(v) for k, v in (doc["splits"] or {}).items()}, sequences=tuple(seqs),
        labelled=bool(doc.get("labelled", True)), licence=str(doc.get("licence") or ""),
        datasheet={str(k): str(v) for k, v in (doc.get("datasheet") or {}).items()},
    )
