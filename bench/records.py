"""What evaluation sections see and return: plain arrays and tables, no files."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .plain import plain


@dataclass
class SequenceTruth:
    """Ground truth and predictions of one sequence, as arrays (what metrics modules see).

    Attributes
    ----------
    sequence_id : str
    timestamps_ns : int64 (F,)
    gt : list of F dicts
        ``track_id`` int (K,), ``class_id`` int (K,), ``center_world`` float (K, 3) m,
        ``num_points`` int (K,), ``range_m`` float (K,) m from the sensor, per frame (every labelled
        object, seen or not).
    tracks : list of F dicts
        ``track_id`` int (T,), ``position`` float (T, 3) m world, ``status`` str (T,).
    xyz : list of F float32 arrays (N_f, 3), m, sensor frame
    point_instance, point_class, clusters : list of F arrays (N_f,)
        Per point: ground-truth instance (0 = none), its class, and the predicted cluster (-1 = none).
    """

    sequence_id: str
    timestamps_ns: np.ndarray
    gt: list[dict] = field(default_factory=list)
    tracks: list[dict] = field(default_factory=list)
    xyz: list[np.ndarray] = field(default_factory=list)
    point_instance: list[np.ndarray] = field(default_factory=list)
    point_class: list[np.ndarray] = field(default_factory=list)
    clusters: list[np.ndarray] = field(default_factory=list)


@dataclass
class EvalInputs:
    """Everything the sections see.

    Attributes
    ----------
    samples : DataFrame
        One row per predicted cluster: ``sequence``, ``frame``, ``cluster``, ``score``,
        ``num_points``, ``range_m`` (centre distance from the sensor), ``instance`` (the ground-truth
        object most of its points hit; 0 = clutter), ``class`` and ``is_drone``.
    sequences : list of SequenceTruth
    timings : DataFrame
        ``timings.csv`` of the run.
    protocol : dict
    tracker : bool
        The method declares that it tracks (``tracker = True``, recorded in ``run.yaml``).
    """

    samples: pd.DataFrame
    sequences: list[SequenceTruth]
    timings: pd.DataFrame
    protocol: dict
    tracker: bool = False


@dataclass
class SectionResult:
    """One section of ``metrics.json`` and its detail tables."""

    metrics: dict[str, dict]
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    extra: dict = field(default_factory=dict)


def metric(value: float, direction: str, unit: str, **extra) -> dict:
    """One entry of a section: value, direction (``higher``/``lower`` is better), unit."""
    v = float(value)
    return {"value": v if np.isfinite(v) else None, "direction": direction, "unit": unit,
            **plain(extra)}
