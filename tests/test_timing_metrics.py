"""metrics/timing.py: percentiles, throughput and real-time factor, derived by hand."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.metrics.timing import TIMING_METRICS, spec_of, timing_summary


def test_hand_derived_figures():
    frame = np.array([0.01, 0.02, 0.03, 0.04])  # 100 ms for 4 frames
    out = timing_summary(frame, {"segment": np.array([0.0, 0.01, 0.01, 0.02])}, sensor_rate_hz=10.0)
    # linear interpolation: p50 between 20 and 30 ms; p95 at 0.85 of the way from 30 to 40 ms
    assert out["frame_p50_ms"] == pytest.approx(25.0)
    assert out["frame_p95_ms"] == pytest.approx(38.5)
    assert out["frame_max_ms"] == pytest.approx(40.0)
    assert out["fps"] == pytest.approx(40.0)
    assert out["realtime_factor"] == pytest.approx(4.0)
    assert out["segment_p50_ms"] == pytest.approx(10.0)
    assert out["segment_p95_ms"] == pytest.approx(18.5)
    assert out["frames"] == 4


def test_every_metric_is_declared():
    out = timing_summary(np.array([0.1]), {"track": np.array([0.05])}, 10.0)
    for name in out:
        spec = spec_of(name)
        assert spec.direction in ("higher", "lower") and spec.unit
    assert TIMING_METRICS["fps"].direction == "higher"
    assert spec_of("track_p95_ms").direction == "lower"
    # a stage's own name may hold underscores: the statistic is the second part from the end
    p50, p95 = spec_of("match_templates_p50_ms"), spec_of("track_p95_ms")
    assert (p50.name, p50.unit) == ("match_templates_p50_ms", "ms")
    assert p50.description == "median wall time of stage 'match_templates'"
    assert p95.description == "95th percentile wall time of stage 'track'"
    with pytest.raises(KeyError):
        spec_of("track_p99_ms")
    with pytest.raises(KeyError):
        spec_of("_p50_ms")  # a stage needs a name


def test_one_frame_zero_times_and_a_1_hz_sensor():
    """A single frame is its own percentile; a frame timed 0 s (a coarse clock) is valid; the
    slowest sensors the generator models turn at 1 Hz."""
    one = timing_summary(np.array([0.1]), {"track": np.array([0.04])}, 1.0)
    assert one["frame_p50_ms"] == pytest.approx(100.0) and one["track_p95_ms"] == pytest.approx(40.0)
    assert one["realtime_factor"] == pytest.approx(10.0)
    out = timing_summary(np.array([0.0, 0.1]), {"s": np.array([0.0, 0.01])}, 10.0)
    assert out["fps"] == pytest.approx(20.0) and out["frame_p50_ms"] == pytest.approx(50.0)
    # stages' medians interpolate too: between 10 and 20 ms
    mid = timing_summary(np.full(4, 0.05), {"s": np.array([0.0, 0.01, 0.02, 0.04])}, 10.0)
    assert mid["s_p50_ms"] == pytest.approx(15.0)
    instant = timing_summary(np.zeros(3), {}, 10.0)  # every frame under the clock's resolution
    assert np.isnan(instant["fps"]) and np.isnan(instant["realtime_factor"]) and instant["frame_max_ms"] == 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="sensor_rate_hz"):
        timing_summary(np.array([0.1]), {}, 0.0)
    with pytest.raises(ValueError, match="stage 'x' has 1 times for 2 frames"):
        timing_summary(np.array([0.1, 0.2]), {"x": np.array([0.1])}, 10.0)
    with pytest.raises(ValueError, match="finite"):
        timing_summary(np.array([np.nan]), {}, 10.0)
