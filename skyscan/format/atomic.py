"""Atomic file writes: a temporary name beside the target, then one rename.

A reader sees the old file or the new one, never a half-written one: the bytes go to a hidden
temporary name in the same folder and :func:`os.replace` puts them in place in one step. Whether the
new bytes also survive a power cut is the ``sync`` choice of :func:`commit`: with it, the file is
fsynced before the rename and its folder after it, so the rename is durable too.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def temp_path(path: Path) -> Path:
    """The hidden temporary name that ``path`` is written under before its rename."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def fsync_dir(folder: Path) -> None:
    """Make the entries of ``folder`` (a rename into it) durable; a no-op where folders cannot be
    opened (Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def commit(tmp: Path, path: Path, sync: bool = True) -> None:
    """Rename ``tmp`` onto ``path`` in one step.

    With ``sync`` (the default), ``tmp`` is fsynced first and the folder after the rename, so that
    after a power cut ``path`` holds the old bytes or the new, whole. Without it the rename is still
    atomic for readers, but the new bytes may be lost to a power cut.
    """
    tmp, path = Path(tmp), Path(path)
    if sync:
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
    os.replace(tmp, path)
    if sync:
        fsync_dir(path.parent)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves the old file or the new, never half;
    fsynced (file and folder)."""
    path = Path(path)
    tmp = temp_path(path)
    try:
        tmp.write_text(text)
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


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
