"""What a folder is: a skyscan dataset, an interrupted skyscan run, or someone else's data.

Destructive operations (``--overwrite``, ``--resume``) act only on what this module proves to be
skyscan's: a ``dataset.yaml`` whose ``format_version`` parses, or skyscan's own journal. A folder
is never taken for a dataset because of the name of a subfolder (a SemanticKITTI tree has a
``sequences/`` too).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from ..version import major

MANIFEST_NAME = "dataset.yaml"
SEQUENCES_DIR = "sequences"
JOURNAL_NAME = ".skyscan-journal.jsonl"

#: The temporary names of :func:`skyscan.format.atomic.temp_path`: ``.<name>.<pid>.tmp``.
TEMP_NAME = re.compile(r"\..+\.\d+\.tmp")


def manifest_is_ours(root: Path) -> bool:
    """Whether ``root/dataset.yaml`` is a mapping whose ``format_version`` is a semantic version."""
    path = Path(root) / MANIFEST_NAME
    try:
        doc = yaml.safe_load(path.read_text())
        major(str(doc["format_version"]))
    except (OSError, UnicodeDecodeError, yaml.YAMLError, TypeError, KeyError, ValueError):
        return False
    return True


def journal_is_ours(root: Path) -> bool:
    """Whether ``root`` holds skyscan's journal: its first line is the run's JSON header."""
    path = Path(root) / JOURNAL_NAME
    try:
        with open(path) as f:
            head = json.loads(f.readline())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(head, dict) and {"config_sha256", "skyscan_version"} <= head.keys()


def foreign_kind(root: Path) -> str | None:
    """A guess at what a folder that is not a skyscan dataset holds, to say so in errors."""
    root = Path(root)
    try:
        meta = root / "metadata.yaml"
        if meta.is_file() and "rosbag2_bagfile_information" in meta.read_text(errors="replace"):
            return "a ROS 2 bag"
        seq = root / SEQUENCES_DIR
        if seq.is_dir() and any(p.is_dir() and (p / "velodyne").is_dir() for p in seq.iterdir()):
            return "a KITTI / SemanticKITTI tree (sequences/NN/velodyne)"
        if any(root.glob("*.bag")):
            return "a folder of ROS 1 bags"
        if any(root.glob("*.mcap")):
            return "a folder of MCAP files (a dataset keeps them under sequences/ beside dataset.yaml)"
    except OSError:  # only a guess for a message: an unreadable folder is just not recognised
        pass
    return None


def missing_manifest(root: Path) -> str:
    """The problem of a folder without ``dataset.yaml``: an interrupted run, or not a dataset."""
    root = Path(root)
    if journal_is_ours(root):
        return (f"{root / MANIFEST_NAME}: missing; {root} is an interrupted skyscan run, not a complete "
                f"skyscan dataset; complete it with skyscan generate ... --resume")
    kind = foreign_kind(root)
    return f"{root}: not a skyscan dataset (no {MANIFEST_NAME}" + (f"; it looks like {kind})" if kind
                                                                    else ")")
