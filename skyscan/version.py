"""Versions: of skyscan itself and of the dataset format it writes."""

from __future__ import annotations

#: skyscan's own version, written here only: ``pyproject.toml`` reads it (setuptools' dynamic
#: ``attr``), so the installed metadata says the same, and no command pays ~30 ms at start-up
#: for ``importlib.metadata`` to look it up.
__version__ = "0.1.0"

#: Semver of the MCAP dataset format. Readers accept the same major and refuse another.
#: 1.1.0 added the ``return`` point field (0 = strongest, 1 = last); 1.0 files read with it 0.
FORMAT_VERSION = "1.1.0"


def major(version: str) -> int:
    """The major number of a semver string; ValueError if it is not one."""
    head = str(version).split(".", 1)[0]
    if not head.isdigit():
        raise ValueError(f"not a semantic version: {version!r}")
    return int(head)
