"""The Velodyne models ``skyscan import velodyne`` reads, in a module of their own so that the
command line can list them without importing the decoder (and NumPy with it)."""

from __future__ import annotations

#: skyscan name -> (velodyne_decoder model name, bundled calibration file or None for the default).
#: ``hdl64e``: the UT-Austin unit's calibration, the same unit as skyscan's own hdl64e model.
MODELS: dict[str, tuple[str, str | None]] = {
    "vlp16": ("VLP16", None), "puck-hires": ("PuckHiRes", None), "hdl32e": ("HDL32E", None),
    "vlp32c": ("VLP32C", None), "vls128": ("VLS128", None),
    "hdl64e": ("HDL64E_S2", "HDL-64E_S1-utexas.yml"), "hdl64e-s3": ("HDL64E_S3", None),
}
