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


# -- the published suites: each one `skyscan bench NAME` loads must be runnable by today's presets --

from skyscan.bench.suites import LEADERBOARDS_DIR, load_suite, suite_names  # noqa: E402

SUITES = suite_names()
ARCHIVED = sorted(LEADERBOARDS_DIR.glob("*/v*/suite.yaml"))


def test_the_suites_are_there():
    assert {"quick", "paper", "range", "hard", "tracking"} <= set(SUITES)


@pytest.mark.parametrize("name", SUITES)
def test_a_current_suite_pins_the_dataset_versions_its_presets_generate(name):
    """A suite pinning a dataset version that its preset no longer generates cannot be rerun
    (`skyscan bench` refuses it before any job): bumping a preset's dataset_version needs a new
    version of every suite that uses it."""
    loaded = load_suite(name)
    assert loaded.frozen
    for key, spec in loaded.suite.datasets.items():
        for seed in spec.seeds:
            cfg, _ = resolve(spec.preset, seed=seed)
            assert cfg.dataset_version == spec.dataset_version, (name, key, spec.preset)


@pytest.mark.parametrize("path", ARCHIVED, ids=[str(p.parent.relative_to(LEADERBOARDS_DIR)) for p in ARCHIVED])
def test_an_archived_suite_is_still_the_frozen_file_of_its_report(path):
    loaded = load_suite(path)
    assert loaded.frozen
    assert f"v{loaded.suite.version}" == path.parent.name
    report = (path.parent / "README.md").read_text()
    assert report.startswith(f"# Leaderboard: {loaded.suite.suite} v{loaded.suite.version}\n")


@pytest.mark.parametrize("name", SUITES)
def test_a_published_report_is_of_the_current_suite(name):
    report = LEADERBOARDS_DIR / name / "README.md"
    if not report.is_file():
        pytest.skip(f"{name}: not published")
    loaded = load_suite(name)
    assert report.read_text().startswith(f"# Leaderboard: {name} v{loaded.suite.version}\n")


@pytest.mark.parametrize("name", SUITES)
def test_a_published_report_says_the_command_that_reruns_its_rows(name):
    """The report's "Regenerate with" command must give its table back: a report of a few methods
    of a `*` suite that said only `skyscan bench NAME` reran every registered method."""
    import json
    import re
    report = LEADERBOARDS_DIR / name / "README.md"
    if not report.is_file():
        pytest.skip(f"{name}: not published")
    cmd = re.search(r"Regenerate with `(skyscan bench [^`]*)`", report.read_text()).group(1)
    tasks = json.loads((report.parent / "results.json").read_text())["tasks"]
    rows = sorted({r["method"] for t in tasks for r in t["rows"]})
    listed = re.search(r"--methods ([\w\- ]+?)(?: --|$)", cmd)
    ranks = load_suite(name).suite.methods
    assert (listed.group(1).split() if listed else sorted(ranks)) == rows, cmd
    assert f"skyscan bench {name} --out DIR" in cmd
