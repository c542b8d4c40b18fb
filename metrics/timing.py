"""Timing statistics of a run: per frame and per stage, percentiles, throughput, real-time factor.

Pure functions over arrays of wall times in seconds; no clocks here (the run harness measures).
Every metric is declared in :data:`TIMING_METRICS` with its direction and unit.

Aggregation: timings are pooled over all frames of all sequences of a run *before* percentiles are
taken (a percentile of per-sequence percentiles is not a percentile of anything), and throughput is
total frames over total time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MetricSpec:
    """What a metric means: how to read its number.

    Attributes
    ----------
    name : str
    direction : {"higher", "lower"}
        Which way is better.
    unit : str
        ``"ms"``, ``"Hz"``, ``"x"`` (a ratio) ...
    description : str
    """

    name: str
    direction: str
    unit: str
    description: str


def _spec(name: str, direction: str, unit: str, description: str) -> tuple[str, MetricSpec]:
    return name, MetricSpec(name, direction, unit, description)


#: The frame-level timing metrics; per-stage ones are ``<stage>_p50_ms`` and ``<stage>_p95_ms``.
TIMING_METRICS: dict[str, MetricSpec] = dict([
    _spec("frame_p50_ms", "lower", "ms", "median wall time of one frame (the method's step)"),
    _spec("frame_p95_ms", "lower", "ms", "95th percentile wall time of one frame"),
    _spec("frame_max_ms", "lower", "ms", "slowest frame"),
    _spec("fps", "higher", "Hz", "frames processed per second of wall time"),
    _spec("realtime_factor", "higher", "x", "fps over the sensor rate (>= 1: keeps up with the sensor)"),
    _spec("frames", "higher", "-", "frames timed"),
])


def stage_spec(stage: str, stat: str) -> MetricSpec:
    """The declaration of ``<stage>_<stat>_ms`` (``stat`` is ``p50`` or ``p95``)."""
    return MetricSpec(f"{stage}_{stat}_ms", "lower", "ms",
                      f"{'median' if stat == 'p50' else '95th percentile'} wall time of stage {stage!r}")


def percentile_ms(seconds: np.ndarray, q: float) -> float:
    """The ``q``-th percentile (linear interpolation, NumPy's default) of ``seconds``, in ms."""
    s = np.asarray(seconds, dtype=np.float64)
    if s.size == 0:
        return float("nan")
    return float(np.percentile(s, q) * 1e3)


def timing_summary(frame_s: np.ndarray, stage_s: Mapping[str, np.ndarray],
                   sensor_rate_hz: float) -> dict[str, float]:
    """Timing metrics of a run.

    Parameters
    ----------
    frame_s : float (F,), s
        Wall time of every frame of every sequence (the harness's measurement of the whole step).
    stage_s : mapping of str to float (F,), s
        Wall time per stage as the method reported it; a stage a frame did not run counts 0.
    sensor_rate_hz : float
        The sensor's sweep rate, for the real-time factor.

    Returns
    -------
    dict of str to float
        The metrics of :data:`TIMING_METRICS` and ``<stage>_p50_ms``, ``<stage>_p95_ms`` per stage.
    """
    if sensor_rate_hz <= 0 or not np.isfinite(sensor_rate_hz):
        raise ValueError(f"sensor_rate_hz must be a positive number, got {sensor_rate_hz}")
    f = np.asarray(frame_s, dtype=np.float64)
    if np.any(f < 0) or not np.all(np.isfinite(f)):
        raise ValueError("frame times must be finite and >= 0")
    total = float(f.sum())
    fps = f.size / total if total > 0 else float("nan")
    out = {
        "frame_p50_ms": percentile_ms(f, 50), "frame_p95_ms": percentile_ms(f, 95),
        "frame_max_ms": float(f.max() * 1e3) if f.size else float("nan"),
        "fps": fps, "realtime_factor": fps / sensor_rate_hz, "frames": float(f.size),
    }
    for stage in sorted(stage_s):
        s = np.asarray(stage_s[stage], dtype=np.float64)
        if s.shape != f.shape:
            raise ValueError(f"stage {stage!r} has {s.size} times for {f.size} frames")
        out[f"{stage}_p50_ms"] = percentile_ms(s, 50)
        out[f"{stage}_p95_ms"] = percentile_ms(s, 95)
    return out


def spec_of(name: str) -> MetricSpec:
    """The declaration of any name :func:`timing_summary` returns."""
    if name in TIMING_METRICS:
        return TIMING_METRICS[name]
    parts = name.rsplit("_", 2)
    if len(parts) != 3 or parts[1] not in ("p50", "p95") or parts[2] != "ms" or not parts[0]:
        raise KeyError(f"no timing metric {name!r}")
    return stage_spec(parts[0], parts[1])
