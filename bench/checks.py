"""Command-line values: range checks, KEY=VALUE readings and output paths; each wrong one is a
clear error naming the option and the value."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import yaml

from skyscan.config import parse_yaml
from skyscan.errors import ConfigError


def at_least(flag: str, value: int | float | None, least: int | float) -> None:
    """:class:`ConfigError` unless ``value`` (None: not given) is at least ``least``."""
    if value is not None and not value >= least:
        raise ConfigError(f"{flag} must be >= {least}, got {value}")


def positive_finite(flag: str, value: float | None) -> None:
    """:class:`ConfigError` unless ``value`` (None: not given) is a finite number above 0."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{flag} must be a finite number > 0, got {value}")


def parse_value(text: str, where: str) -> Any:
    """A command-line value (``--param``, ``--set``): an integer (``3``, ``012`` is 12), a float
    (``0.5``, ``.5``, ``1e-3``, ``inf``), ``true``/``false``, ``null`` (or nothing), a list or
    mapping (``[1, 2]``, ``{"min_steps": 0}``, ``{a: 1}``), else the text itself. Plain YAML would
    read ``1e-3`` as a string, ``012`` as octal and ``yes`` as true."""
    t = text.strip()
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("", "null", "none", "~"):
        return None
    if re.fullmatch(r"[+-]?\d[\d_]*", t):
        return int(t)
    try:
        return float(t)
    except ValueError:
        pass
    if t[0] in "[{":
        try:
            return json.loads(t)
        except json.JSONDecodeError:
            pass
        try:  # a flow collection with bare words: {a: 1}
            value = parse_yaml(t)
        except yaml.YAMLError as e:
            raise ConfigError(f"{where}: {t!r} is not a valid list or mapping "
                              f"({' '.join(str(e).split())})") from None
        if isinstance(value, (list, dict)):
            return value
    return t


def key_values(items: list[str] | None, option: str) -> dict[str, Any]:
    """``KEY=VALUE`` items of ``option`` -> {key: :func:`parse_value`}; one error for a malformed item."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{option} {item!r}: expected KEY=VALUE")
        out[key.strip()] = parse_value(value, f"{option} {item!r}")
    return out


def file_above(path: Path) -> Path | None:
    """The nearest existing folder above ``path`` where that is a file instead: nothing can be
    made under it (None where the path can be made)."""
    ancestor = next((p for p in Path(path).parents if p.exists()), None)
    return ancestor if ancestor is not None and not ancestor.is_dir() else None


def output_file(option: str, path: Path | None, parent_must_exist: bool = True) -> None:
    """:class:`ConfigError` now, not after minutes of work, for an output file that cannot be
    written: a folder, a path under a file, or (``parent_must_exist``) one under a missing folder."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is a folder; give the file to write")
    blocking = file_above(path)
    if blocking is not None:
        raise ConfigError(f"{option} {path}: {blocking} is a file, not a folder")
    if parent_must_exist and not path.parent.is_dir():
        raise ConfigError(f"{option} {path}: no folder {path.parent}")
