"""skyscan: drone detection and tracking in ground-based LiDAR.

The core package holds the data contract (:mod:`skyscan.frame`, :mod:`skyscan.taxonomy`), the MCAP
dataset format (:mod:`skyscan.format`), typed config loading (:mod:`skyscan.config`), the error
hierarchy (:mod:`skyscan.errors`) and the method registry (:mod:`skyscan.registry`). It imports no
sibling package.
"""

from .api import open
from .errors import SkyscanError
from .frame import POINT_FIELDS, Frame, ObjectLabel, Points, SequenceInfo
from .version import FORMAT_VERSION, __version__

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
