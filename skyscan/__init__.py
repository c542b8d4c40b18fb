"""skyscan: drone detection and tracking in ground-based LiDAR.

The core package holds the data contract (:mod:`skyscan.frame`, :mod:`skyscan.taxonomy`), the MCAP
dataset format (:mod:`skyscan.format`), typed config loading (:mod:`skyscan.config`), the error
hierarchy (:mod:`skyscan.errors`) and the method registry (:mod:`skyscan.registry`). It imports no
sibling package.

The names below are imported on first use (PEP 562): ``import skyscan`` itself loads only the
errors and the versions, so code that needs no more (a plugin registering a method, a script
using the errors or the config loader, ``skyscan --help``) does not pay for NumPy, protobuf and
the MCAP reader.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from .errors import SkyscanError
from .version import FORMAT_VERSION, __version__

if TYPE_CHECKING:
    from .api import open
    from .frame import POINT_FIELDS, Frame, ObjectLabel, Points, SequenceInfo

#: Public name -> the module that defines it.
_LAZY = {"open": ".api", "POINT_FIELDS": ".frame", "Frame": ".frame", "ObjectLabel": ".frame",
         "Points": ".frame", "SequenceInfo": ".frame"}

__all__ = [
    "FORMAT_VERSION",
    "POINT_FIELDS",
    "Frame",
    "ObjectLabel",
    "Points",
    "SequenceInfo",
    "SkyscanError",
    "__version__",
    "open",
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'skyscan' has no attribute {name!r}")
    value = getattr(import_module(module, __name__), name)
    globals()[name] = value  # later lookups are plain attribute reads
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
