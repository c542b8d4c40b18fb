"""Every registered method passes skyscan.testing's conformance check; broken ones do not."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.method import MethodBase
from skyscan.registry import methods
from skyscan.results import Detections, FrameResult
from skyscan.testing import ConformanceError, check_method

from bench_helpers import GroundTruthOracle


def small(name: str) -> dict:
    """Few training epochs and one thread, so the check stays fast (it tests the contract, not skill)."""
    defaults = methods.create(name).get_params()
    fast = {k: v for k, v in {"epochs": 1, "threads": 1, "min_steps": 0}.items() if k in defaults}
    if "detector" in defaults:  # a tracker that trains its own detector
        fast["detector"] = {"epochs": 1, "threads": 1, "min_steps": 0}
    return fast


@pytest.mark.parametrize("name", methods.names())
def test_registered_method_conforms(name):
    assert check_method(name, params=small(name)) == [
        "constructor contract", "shapes, dtypes and ranges on every frame", "empty frame", "reset",
        "determinism"]


def test_the_example_plugin_is_registered():
    reg = methods.get("grid-gauss")
    assert "skyscan-grid" in reg.source and "entry point" in reg.source


class _Base(GroundTruthOracle):
    pass


class ScoresAboveOne(_Base):
    def step(self, frame):
        r = super().step(frame)
        d = r.detections
        return FrameResult(r.timestamp_ns, r.clusters, Detections(d.center, d.extent, d.num_points,
                                                                   d.score + 1.0), r.tracks)


class Unseeded(_Base):
    """Learns from an unseeded generator: each fit differs."""

    def fit(self, frames):
        self.bias_ = np.float32(np.random.default_rng().random() * 0.5)
        return self

    def step(self, frame):
        r = super().step(frame)
        d = r.detections
        return FrameResult(r.timestamp_ns, r.clusters, Detections(d.center, d.extent, d.num_points,
                                                                   d.score * 0.5 + self.bias_), r.tracks)


class WrongCounts(_Base):
    def step(self, frame):
        r = super().step(frame)
        d = r.detections
        return FrameResult(r.timestamp_ns, r.clusters, Detections(d.center, d.extent, d.num_points + 1,
                                                                   d.score), r.tracks)


class FailsOnEmpty(_Base):
    def step(self, frame):
        if len(frame.points) == 0:
            raise IndexError("no points")
        return super().step(frame)


class Remembers(_Base):
    def reset(self):
        pass

    def step(self, frame):
        self.count_ = getattr(self, "count_", 0) + 1
        r = super().step(frame)
        return FrameResult(r.timestamp_ns, r.clusters, r.detections, r.tracks[:1] if self.count_ > 1 else ())


class NotAMethod:
    def __init__(self):
        pass


@pytest.mark.parametrize("factory, check", [
    (ScoresAboveOne, "scores in \\[0, 1\\]"),
    (Unseeded, "determinism under a seed"),
    (WrongCounts, "num_points counts the cluster's points"),
    (Remembers, "reset forgets the sequence"),
    (NotAMethod, "the Method protocol"),
])
def test_broken_methods_fail_the_named_check(factory, check):
    with pytest.raises(ConformanceError, match=check):
        check_method(factory)


def test_a_crash_on_an_empty_frame_propagates():
    with pytest.raises(IndexError, match="no points"):
        check_method(FailsOnEmpty)


def test_the_oracle_itself_conforms():
    assert "determinism" in check_method(GroundTruthOracle)
    assert isinstance(GroundTruthOracle(), MethodBase)
