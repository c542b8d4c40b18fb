"""Writes tests/golden/v1/: a tiny dataset in format 1.0.0, committed so that every later reader
must still read it. Run once, from the repository root, when the format's major version is born:

    python tests/golden/make_golden.py

Never regenerate it for the same major version: the point is that the bytes stay as they were.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from conftest import write_dataset  # noqa: E402

if __name__ == "__main__":
    out = Path(__file__).parent / "v1"
    shutil.rmtree(out, ignore_errors=True)
    write_dataset(out, n_sequences=2, n_frames=2, n_points=40)
    print(f"wrote {out}")
