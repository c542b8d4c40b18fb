"""Fitted methods cached per results folder, so a suite fits a method once for the tasks that
train it alike.

The key is the method's name, its parameters, the training dataset's content hash and the training
sequence ids; the cache holds only skyscan's own pickles (``OUT/models/<key>.pkl``) and belongs to
the code that wrote it.
"""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path
from typing import Any

import yaml

from skyscan.format.atomic import commit, temp_path

from .plain import plain


def fit_key(method: str, params: dict, train_sha256: str, train_ids: list[str]) -> str:
    """What identifies a fit: method, parameters, training data and sequences."""
    doc = yaml.safe_dump({"method": method, "params": plain(params), "train": train_sha256,
                          "sequences": list(train_ids)}, sort_keys=True)
    return hashlib.sha256(doc.encode()).hexdigest()[:32]


def load_fitted(cache: Path | None, key: str) -> Any | None:
    """The fitted method saved under ``key``, or None: none saved, or one that no longer loads (a
    damaged file, a pickle of code since changed), which the caller fits again and overwrites.
    The cache holds only skyscan's own pickles."""
    path = Path(cache) / f"{key}.pkl" if cache is not None else None
    if path is None or not path.is_file():
        return None
    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except Exception:  # unpickling a damaged file can raise almost anything
        return None


def save_fitted(cache: Path | None, key: str, method: Any) -> None:
    """Pickle a fitted method under ``key`` (atomically); a method that does not pickle is refit."""
    if cache is None:
        return
    Path(cache).mkdir(parents=True, exist_ok=True)
    path = Path(cache) / f"{key}.pkl"
    tmp = temp_path(path)
    try:
        with open(tmp, "wb") as f:
            pickle.dump(method, f, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError):
        tmp.unlink(missing_ok=True)
        return
    commit(tmp, path)
