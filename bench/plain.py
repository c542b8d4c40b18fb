"""Values as YAML/JSON-safe builtins, for run records, metrics and leaderboards."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def plain(value: Any) -> Any:
    """``value`` as YAML/JSON-safe builtins (numpy scalars and arrays, tuples, paths)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


def read_json(path: Path, error: type[Exception], hint: str = "") -> dict:
    """The JSON object in a results file (``job.json``, ``metrics.json``, ``suite.json``);
    ``error`` naming the file (and ``hint``, what to do) where it is damaged: not JSON, or not an
    object."""
    end = f"; {hint}" if hint else ""
    try:
        doc = json.loads(Path(path).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise error(f"{path}: damaged, not valid JSON ({e}){end}") from None
    if not isinstance(doc, dict):
        raise error(f"{path}: damaged, a JSON {type(doc).__name__} where an object belongs{end}")
    return doc
