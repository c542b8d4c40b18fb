"""The configs the README's figures were generated from (bench/configs) still load: a renamed key or
a preset that changed shape fails here, not in a reader's first command."""

from pathlib import Path

import pytest

from skyscan.generators.presets import resolve

CONFIGS = sorted((Path(__file__).parents[1] / "bench" / "configs").rglob("*.yaml"))


def test_there_are_configs():
    assert len(CONFIGS) >= 9  # 3 at the top, 6 under sensors/


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_a_committed_config_loads_with_the_model_its_name_says(path):
    cfg, _ = resolve(path)
    assert cfg.name == path.stem
    for model in ("os128", "vlp16", "dome64"):
        if path.stem.endswith(model):
            assert {g.sensor.model for g in cfg.groups} == {model}
