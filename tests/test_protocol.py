"""The protocol runner end to end on a tiny hand-made dataset (features baseline: fast)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skyscan.bench.cli import main
from skyscan.bench.protocol import ABLATION_VARIANTS, ProtocolError, _draws, create, has_ground, run
from skyscan.bench.protocol_cli import parse_sets
from skyscan.format import DatasetWriter, SequenceWriter

from conftest import make_info
from test_voxnet_pipeline import _scene


def _one_frame_dataset(root, name: str, frames: list, train: int):
    """A dataset of one-frame sequences ``s000``, ``s001``, ... (the first ``train`` in the train split)."""
    w = DatasetWriter(root, config_sha256="0" * 64)
    ids = [f"s{k:03d}" for k in range(len(frames))]
    for sid, frame in zip(ids, frames):
        with SequenceWriter(w.sequence_path(sid), make_info(sid), "handmade: true\n",
                            box_lifetime_ns=150_000_000) as sw:
            sw.write(frame)
        w.add(sw.record)
    w.finish(name=name, dataset_version="1", seed=7, preset="handmade", config={"groups": []},
             order=ids, splits={"train": ids[:train], "test": ids[train:]})
    return root


def _column(rng):
    """One frame of a tree-like column (class 2) 10-20 m away, and nothing else."""
    from test_voxnet_pipeline import _frame

    xyz = rng.uniform([-0.2, -0.2, -1.5], [0.2, 0.2, 1.5], (60, 3)) + [0, rng.uniform(10, 20), 0]
    return _frame(xyz, np.full(60, 2), np.full(60, 2))


@pytest.fixture(scope="module")
def plates(tmp_path_factory):
    """40 one-frame sequences of a plate (drone) and a column (tree); 30 train, 10 test."""
    rng = np.random.default_rng(0)
    return _one_frame_dataset(tmp_path_factory.mktemp("plates") / "ds", "plates",
                              [_scene(rng) for _ in range(40)], 30)


def test_draws_scale_to_the_pool_and_do_not_overlap():
    (tr, te), = _draws(370, 1, 0)
    assert (len(tr), len(te)) == (270, 100) and not set(tr) & set(te)
    (tr, te), = _draws(10_000, 1, 0)
    assert (len(tr), len(te)) == (2700, 1000)


def test_paper_and_held_out_protocols(plates, tmp_path):
    params = {"rbnn-features": {"radius": 0.5, "min_size": 3, "max_iter": 20, "min_samples_leaf": 3}}
    res = run("paper", plates, tmp_path / "p.json", ["rbnn-features"], params, shuffles=3, boot=20, log=lambda m: None)
    m = res["methods"]["rbnn-features"]
    assert (m["samples"], m["drones"]) == (80, 40)
    assert len(m["splits"]) == 3 and all(s["n"] == 21 for s in m["splits"])  # 80/3700 of 1000
    assert m["summary"]["roc_auc"]["mean"] == 1.0  # plates and columns are trivially apart
    assert json.loads((tmp_path / "p.json").read_text())["meta"]["dataset_name"] == "plates"
    res = run("held-out", plates, tmp_path / "h.json", ["rbnn-features"], params, repeats=2, boot=10,
              log=lambda m: None)
    h = res["methods"]["rbnn-features"]["splits"]
    assert len(h) == 2 and h[0]["n"] == 20 and h[0]["train_samples"] == 60


def test_cli_protocol_and_bad_parameters(plates, tmp_path, capsys):
    out = tmp_path / "c.json"
    rc = main(["protocol", "paper", "--dataset", str(plates), "--out", str(out), "--methods", "rbnn-features",
               "--shuffles", "1", "--bootstrap", "5", "--set", "radius=0.5", "--set", "rbnn-features:max_iter=10",
               "--set", "min_samples_leaf=3"])
    assert rc == 0 and json.loads(out.read_text())["methods"]["rbnn-features"]["params"]["max_iter"] == 10
    rc = main(["protocol", "paper", "--dataset", str(plates), "--out", str(out), "--methods", "rbnn-features",
               "--set", "no_such_param=1"])
    assert rc == 1 and "no_such_param" in capsys.readouterr().err
    with pytest.raises(ProtocolError, match="METHOD"):
        parse_sets(["radius"], ["rbnn-voxnet"])
    assert parse_sets(["rbnn-voxnet:sigma_per_m=0", "seed=3"], ["rbnn-voxnet", "rbnn-features"]) == {
        "rbnn-voxnet": {"sigma_per_m": 0, "seed": 3}, "rbnn-features": {"seed": 3}}


@pytest.fixture(scope="module")
def columns(tmp_path_factory):
    """12 one-frame sequences of a tree-like column and no drone."""
    rng = np.random.default_rng(1)
    return _one_frame_dataset(tmp_path_factory.mktemp("columns") / "ds", "columns",
                              [_column(rng) for _ in range(12)], 8)


@pytest.mark.parametrize("protocol", ["paper", "ablation"])
def test_a_dataset_without_drones_is_one_line_before_any_training(columns, tmp_path, capsys, protocol):
    out = tmp_path / "p.json"
    rc = main(["protocol", protocol, "--dataset", str(columns), "--out", str(out), "--methods", "rbnn-features",
               "--set", "radius=0.5"])
    err = capsys.readouterr().err.strip().splitlines()  # progress lines, then the one error
    assert rc == 1 and err[-1].startswith("skyscan protocol: error: "), err
    assert "shuffle 0 draws 0 drones" in err[-1] and "needs drones and non-drones on both sides" in err[-1]
    assert not any("Traceback" in line for line in err) and not out.exists()


@pytest.fixture(scope="module")
def one_drone(tmp_path_factory):
    """12 one-frame sequences of a column; the first (in the train split) has a plate (drone) too."""
    rng = np.random.default_rng(2)
    return _one_frame_dataset(tmp_path_factory.mktemp("one-drone") / "ds", "one-drone",
                              [_scene(rng) if k == 0 else _column(rng) for k in range(12)], 8)


def test_a_side_without_drones_is_refused_though_the_other_has_one(one_drone, tmp_path):
    """One drone in all: whichever side of a draw holds it, the other has none, and held-out's test
    split has none; both protocols refuse before any training, naming the counts."""
    params = {"rbnn-features": {"radius": 0.5, "min_size": 3}}
    with pytest.raises(ProtocolError, match=r"shuffle 0 draws [01] drones among \d+ training and [01] among"):
        run("paper", one_drone, tmp_path / "p.json", ["rbnn-features"], params, shuffles=1, log=lambda m: None)
    with pytest.raises(ProtocolError, match="held-out needs drones and non-drones in both splits"):
        run("held-out", one_drone, tmp_path / "h.json", ["rbnn-features"], params, repeats=1, log=lambda m: None)


def test_the_segmentation_sweep_of_a_dataset_without_points_says_n_a(tmp_path, capsys):
    from conftest import write_dataset

    data = write_dataset(tmp_path / "empty", n_sequences=2, n_frames=2, n_points=0)
    out = tmp_path / "seg.json"
    assert main(["protocol", "segmentation", "--dataset", str(data), "--out", str(out), "--radii", "0.5",
                 "--min-sizes", "3"]) == 0
    assert "PQ n/a" in capsys.readouterr().err
    run = json.loads(out.read_text())["runs"][0]
    assert run["all"]["pq"] is None and run["all"]["false_clusters"] == 0


def test_the_ablation_variants_turn_off_the_blur_and_fill_the_grid():
    """What the ablation compares, as the detector's grids show it: 'sigma-off' leaves the occupancy
    unblurred (only 0 and 1), where the default blurs a cluster 40 m away; 'unit-cube' stretches
    a 0.6 m cluster over the whole grid, where metric voxels (0.15 m) leave it a few voxels wide."""
    from skyscan.methods.samples import ClusterBatch

    rng = np.random.default_rng(3)
    xyz = rng.uniform(-0.3, 0.3, (200, 3)) + [40.0, 0.0, 2.0]
    batch = ClusterBatch.from_labels(xyz, np.zeros(200, int))
    grid = lambda params: create("rbnn-voxnet", params).describe(batch)[0]  # noqa: E731
    default, off = grid({}), grid(ABLATION_VARIANTS["sigma-off"])
    assert set(np.unique(off)) == {0.0, 1.0} and len(np.unique(default)) > 2
    occupied = lambda g: np.flatnonzero((g > 0).any(axis=(1, 2)))  # noqa: E731  x slices with points
    unit, metric = occupied(grid({**ABLATION_VARIANTS["unit-cube"], **ABLATION_VARIANTS["sigma-off"]})), occupied(off)
    assert metric.max() - metric.min() <= 5 and unit.max() - unit.min() >= len(default) - 3


def test_ground_removal_follows_the_datasets_resolved_config():
    from types import SimpleNamespace

    def ds(config):
        return SimpleNamespace(manifest=SimpleNamespace(config=config))

    assert has_ground(ds({"groups": [{"scene": {"ground": False}}, {"scene": {"ground": True}}]}))
    assert not has_ground(ds({"groups": [{"scene": {"ground": False}}, {"scene": {}}]}))
    assert not has_ground(ds(None)) and not has_ground(ds({"groups": []}))
