"""Range checks of command-line numbers, each one clear error naming the option and the value."""

from __future__ import annotations

import math

from skyscan.errors import ConfigError


def at_least(flag: str, value: int | float | None, least: int | float) -> None:
    """:class:`ConfigError` unless ``value`` (None: not given) is at least ``least``."""
    if value is not None and not value >= least:
        raise ConfigError(f"{flag} must be >= {least}, got {value}")


def positive_finite(flag: str, value: float | None) -> None:
    """:class:`ConfigError` unless ``value`` (None: not given) is a finite number above 0."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{flag} must be a finite number > 0, got {value}")
