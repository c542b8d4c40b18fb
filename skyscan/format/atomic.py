"""Atomic file writes: a temporary name beside the target, fsync, then rename."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def temp_path(path: Path) -> Path:
    """The hidden temporary name that ``path`` is written under before its rename."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def commit(tmp: Path, path: Path, sync: bool = True) -> None:
    """Rename ``tmp`` onto ``path`` in one step (after an fsync, unless ``sync`` is False)."""
    if sync:
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
    os.replace(tmp, path)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves the old file or the new, never half."""
    path = Path(path)
    tmp = temp_path(path)
    tmp.write_text(text)
    commit(tmp, path)


def sha256_file(path: Path, block: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(block):
            h.update(chunk)
    return h.hexdigest()


def checksum_problem(path: Path, expected: str) -> str | None:
    """None if ``path`` hashes to ``expected``, else the one-line problem naming the file."""
    got = sha256_file(path)
    if got == expected:
        return None
    return f"{path}: sha256 {got[:16]}… does not match the manifest's {expected[:16]}…"
