"""What counts as a number among a method's parameters, for the checks its ``fit`` runs on them.

A parameter arrives as the user typed it (``--param`` values are YAML), so a bool, a string or NaN
must be told from a number here, and NumPy's scalar types taken as Python's are.
"""

from __future__ import annotations

import math

import numpy as np


def is_real(value) -> bool:
    """A finite real number (Python's or NumPy's), not a bool."""
    return isinstance(value, (int, float, np.integer, np.floating)) \
        and not isinstance(value, (bool, np.bool_)) and math.isfinite(value)


def is_whole(value) -> bool:
    """An integer (Python's or NumPy's), not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
