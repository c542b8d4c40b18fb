"""YAML into frozen, typed dataclasses; unknown or mistyped keys name the key and the file."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest

from skyscan.config import config_sha256, dump_yaml, from_dict, load_yaml, merge, to_dict
from skyscan.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    sigma_m: float = 0.02
    kind: Literal["a", "b"] = "a"


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    count: int = 3
    span_m: tuple[float, float] = (0.3, 1.2)
    tags: tuple[str, ...] = ()
    limit: float | None = None
    inner: Inner = field(default_factory=Inner)


def test_defaults_and_nested_values():
    cfg = from_dict(Outer, {"count": 5, "span_m": [1, 2], "inner": {"sigma_m": 1}})
    assert cfg == Outer(count=5, span_m=(1.0, 2.0), inner=Inner(sigma_m=1.0))
    assert isinstance(cfg.inner.sigma_m, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.count = 1  # type: ignore[misc]


def test_round_trip_through_yaml(tmp_path: Path):
    cfg = Outer(tags=("p", "q"), limit=2.5, inner=Inner(kind="b"))
    path = tmp_path / "c.yaml"
    path.write_text(dump_yaml(cfg))
    assert load_yaml(Outer, path) == cfg
    assert config_sha256(cfg) == config_sha256(load_yaml(Outer, path))
    assert to_dict(cfg)["span_m"] == [0.3, 1.2]


def test_unknown_key_names_key_and_file(tmp_path: Path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: y\ninner:\n  sigmaa_m: 0.1\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: unknown key 'inner.sigmaa_m' \(known at inner: sigma_m, kind\)"):
        load_yaml(Outer, path)


@pytest.mark.parametrize("doc, message", [
    ({"count": "three"}, "count must be an integer, got 'three'"),
    ({"count": True}, "count must be an integer, got True"),
    ({"inner": {"sigma_m": "small"}}, "inner.sigma_m must be a number"),
    ({"inner": {"kind": "c"}}, "inner.kind must be one of 'a', 'b', got 'c'"),
    ({"span_m": [1, 2, 3]}, "span_m must have 2 items, got 3"),
    ({"tags": "p"}, "tags must be a list"),
    ({"inner": 4}, "inner must be a mapping"),
])
def test_mistyped_values(doc, message):
    with pytest.raises(ConfigError) as e:
        from_dict(Outer, doc, source="cfg.yaml")
    assert str(e.value).startswith("cfg.yaml: ") and message in str(e.value)


def test_bad_yaml_and_missing_file(tmp_path: Path):
    path = tmp_path / "broken.yaml"
    path.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="broken.yaml: not valid YAML"):
        load_yaml(Outer, path)
    with pytest.raises(ConfigError, match="nope.yaml: no such config file"):
        load_yaml(Outer, tmp_path / "nope.yaml")


def test_merge_is_deep():
    assert merge({"a": {"b": 1, "c": 2}, "d": 1}, {"a": {"c": 3}}) == {"a": {"b": 1, "c": 3}, "d": 1}


def test_exponent_floats_read_as_numbers(tmp_path: Path):
    """PyYAML follows YAML 1.1, whose floats need a dot: ``2e-3`` was the string '2e-3', and a
    config saying ``attenuation_per_m: 2e-3`` was refused as 'must be a number'."""
    from skyscan.config import parse_yaml
    from skyscan.generators.presets import resolve

    assert parse_yaml("[2e-3, 1E3, -1.5e-2, +3e0, .5e1, 1.0e-05, 1_0e1, 012, 1e, e3, '1e-3']") == \
        [0.002, 1000.0, -0.015, 3.0, 5.0, 1e-05, 100.0, 10, "1e", "e3", "1e-3"]
    cfg = tmp_path / "c.yaml"
    cfg.write_text("preset: tiny\nsensor: {noise: {attenuation_per_m: 2e-3}}\n")
    assert resolve(cfg)[0].groups[0].sensor.noise.attenuation_per_m == 0.002


def test_negative_zero_is_zero(tmp_path: Path):
    """A -0.0 passed the >= 0 checks, then NumPy refused it as a scale ('scale < 0') mid-generation."""
    import math

    import numpy as np

    from skyscan.generators.presets import resolve
    from skyscan.generators.sequence import generate_frames

    cfg = tmp_path / "c.yaml"
    cfg.write_text("preset: tiny\nsensor: {noise: {per_laser_bias_sigma_m: -0.0, range_sigma_m: -0.0}}\n")
    noise = resolve(cfg)[0].groups[0].sensor.noise
    assert math.copysign(1.0, noise.per_laser_bias_sigma_m) == 1.0 == math.copysign(1.0, noise.range_sigma_m)
    group = resolve(cfg)[0].groups[0]
    (frame,) = list(generate_frames(group, np.random.SeedSequence(0)))[:1]
    assert len(frame.points) > 0
