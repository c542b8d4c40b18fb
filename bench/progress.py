"""Progress bars for long work: shown on a terminal, silent otherwise."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress(total: int, desc: str, enabled: bool | None = None, initial: int = 0,
             unit: str = "seq") -> tqdm:
    """A tqdm bar on stderr, off when stderr is not a terminal (unless ``enabled`` says otherwise)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, initial=initial, disable=not enabled, unit=unit,
                file=sys.stderr, dynamic_ncols=True)
