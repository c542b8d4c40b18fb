"""Whole-dataset generation: determinism across workers, resume after a kill, the CLI."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skyscan.bench.cli import main
from skyscan.format import Dataset, validate_dataset
from skyscan.generators.dataset import generate_dataset
from skyscan.generators.presets import resolve


def _shas(root: Path) -> dict[str, str]:
    return {s.id: s.sha256 for s in Dataset(root).manifest.sequences}


@pytest.fixture(scope="module")
def tiny_serial(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("serial") / "tiny"
    cfg, preset = resolve("tiny")
    generate_dataset(cfg, out, preset=preset, workers=1)
    return out


def test_same_seed_same_dataset_with_any_worker_count(tiny_serial: Path, tmp_path: Path):
    cfg, preset = resolve("tiny")
    generate_dataset(cfg, tmp_path / "par", preset=preset, workers=2)
    assert _shas(tmp_path / "par") == _shas(tiny_serial)  # byte-identical files
    a, b = Dataset(tiny_serial), Dataset(tmp_path / "par")
    for sid in a.sequence_ids:
        for fa, fb in zip(a.frames(sid), b.frames(sid), strict=True):
            assert fa.points.equals(fb.points) and fa.objects == fb.objects


def test_another_seed_gives_another_dataset(tiny_serial: Path, tmp_path: Path):
    cfg, preset = resolve("tiny", seed=1)
    generate_dataset(cfg, tmp_path / "s1", preset=preset, workers=1)
    assert set(_shas(tmp_path / "s1").values()).isdisjoint(_shas(tiny_serial).values())


def test_dataset_records_seed_config_and_labels(tiny_serial: Path):
    ds = Dataset(tiny_serial)
    m = ds.manifest
    assert m.preset == "tiny" and m.seed == 0 and m.config["name"] == "tiny"
    assert validate_dataset(tiny_serial, checksums=True).ok
    assert sorted(m.splits["train"] + m.splits["test"]) == sorted(ds.sequence_ids)
    with ds.open("linear-00000") as r:
        assert r.info.preset == "tiny" and r.info.sensor == "hdl64e" and r.num_frames == 5
        assert "name: tiny" in r.config_yaml()
        frames = list(r)
    tracks = [{o.track_id for o in f.objects} for f in frames]
    assert all(t == tracks[0] for t in tracks)  # persistent track ids
    for f in frames:
        assert np.all(np.isin(f.points.instance, [0] + [o.track_id for o in f.objects]))
        for o in f.objects:
            assert o.num_points == int((f.points.instance == o.track_id).sum())
            assert o.visible == (o.num_points > 0)
    drone = [o for o in frames[0].objects if o.class_id == 1][0]
    assert 10.0 <= np.hypot(*drone.velocity[:2]) <= 15.5


def test_cli_refuses_a_non_empty_folder(tmp_path: Path, capsys):
    out = tmp_path / "d"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["generate", "tiny", "--out", str(out), "--no-progress"]) == 1
    assert "not empty" in capsys.readouterr().err
    assert main(["generate", "tiny", "--out", str(out), "--overwrite", "--no-progress"]) == 1
    assert "not a skyscan dataset folder" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def test_cli_generate_then_overwrite(tmp_path: Path, tiny_serial: Path, capsys):
    out = tmp_path / "d"
    assert main(["generate", "tiny", "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    assert main(["generate", "tiny", "--out", str(out), "--overwrite", "--no-progress"]) == 0
    assert _shas(out) == _shas(tiny_serial)


def _count_lines(path: Path) -> int:
    try:
        return len(path.read_text().splitlines())
    except FileNotFoundError:
        return 0


def test_resume_after_a_killed_run_gives_the_uninterrupted_dataset(tmp_path: Path):
    cfg_path = tmp_path / "many.yaml"
    cfg_path.write_text("preset: tiny\ngroups:\n  - {name: scene, scenario: static, count: 60}\n")
    whole = tmp_path / "whole"
    cfg, preset = resolve(cfg_path)
    generate_dataset(cfg, whole, preset=preset, workers=1)

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "skyscan.bench.cli", "generate", str(cfg_path), "--out", str(out),
           "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = out / ".skyscan-journal.jsonl"
    deadline = time.time() + 120
    while _count_lines(journal) < 6 and proc.poll() is None and time.time() < deadline:
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "dataset.yaml").exists(), "the run finished before it could be killed"
    assert not validate_dataset(out).ok
    # damage one finished sequence: resume must redo it rather than keep it
    done = sorted((out / "sequences").glob("scene-*.mcap"))
    assert len(done) >= 5
    done[0].write_bytes(done[0].read_bytes()[:100])

    assert main(["generate", str(cfg_path), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert _shas(out) == _shas(whole)
    assert validate_dataset(out, checksums=True).ok
    assert not any(p.name.endswith(".tmp") for p in (out / "sequences").iterdir())
    # resuming a complete dataset is a no-op; with another config it is an error
    assert main(["generate", str(cfg_path), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert _shas(out) == _shas(whole)
    assert main(["generate", str(cfg_path), "--seed", "9", "--out", str(out), "--resume",
                 "--no-progress"]) == 1


def test_ctrl_c_says_how_to_resume_and_resume_completes(tmp_path: Path):
    """SIGINT mid-run: exit 130, one line that names --resume (no traceback), the journal kept; the
    advised command then completes a valid dataset."""
    cfg_path = tmp_path / "many.yaml"
    cfg_path.write_text("preset: tiny\ngroups:\n  - {name: scene, scenario: static, count: 60}\n")
    out = tmp_path / "stopped"
    cmd = [sys.executable, "-m", "skyscan.bench.cli", "generate", str(cfg_path), "--out", str(out),
           "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    journal = out / ".skyscan-journal.jsonl"
    deadline = time.time() + 120
    while _count_lines(journal) < 4 and proc.poll() is None and time.time() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1].strip().splitlines()
    assert not (out / "dataset.yaml").exists(), "the run finished before it could be interrupted"
    assert proc.returncode == 130
    assert len(err) == 1 and "interrupted" in err[0] and "--resume" in err[0], err
    assert main(["generate", str(cfg_path), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert validate_dataset(out, checksums=True).ok


def test_resume_refuses_another_config(tmp_path: Path, capsys):
    out = tmp_path / "d"
    cfg, preset = resolve("tiny")
    from skyscan.format import DatasetWriter
    from skyscan.config import config_sha256
    DatasetWriter(out, config_sha256(cfg))  # an interrupted run that wrote nothing yet
    assert main(["generate", "tiny", "--seed", "3", "--out", str(out), "--resume", "--no-progress"]) == 1
    assert "another config" in capsys.readouterr().err


def test_generated_files_pass_rerun_mcap_check(tiny_serial: Path):
    from test_format_roundtrip import _rerun

    if not _rerun():
        pytest.skip("the rerun binary ships with rerun-sdk")
    for name in ("linear-00000.mcap", "scene-00000.mcap"):
        out = subprocess.run([_rerun(), "mcap", "check", "--full", str(tiny_serial / "sequences" / name)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stdout + out.stderr
        assert sum(line.split()[0] == "ok" for line in out.stdout.splitlines()
                   if line.strip().startswith(("ok", "warn", "err"))) == 4


def test_impossible_layout_is_one_clear_cli_error(tmp_path: Path, capsys):
    cfg_path = tmp_path / "crowded.yaml"
    cfg_path.write_text("preset: tiny\nscene: {field_size_m: 12.0, trees: [40, 40], max_tries: 30}\n"
                        "groups:\n  - {name: scene, scenario: static, count: 2}\n")
    out = tmp_path / "d"
    assert main(["generate", str(cfg_path), "--out", str(out), "--workers", "2", "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sequence scene-0000" in err[0] and "cannot place object" in err[0]
    assert not validate_dataset(out).ok


def test_test_split_shares_no_tree_or_airframe_with_training():
    from skyscan.generators.dataset import plan, splits, test_pools
    from skyscan.generators.catalogue import random_drone, random_tree_mesh

    cfg, _ = resolve("paper")
    g = cfg.groups[0]
    assert cfg.disjoint_pools and len(splits(cfg)["test"]) == 200 and len(plan(cfg)) == 1000
    rng = np.random.default_rng(0)
    train_scene, test_scene = g.scene, test_pools(g).scene

    def vertices(mesh):
        return mesh.vertices.round(9).tobytes()

    train = {vertices(random_tree_mesh(rng, train_scene)) for _ in range(400)}
    test = {vertices(random_tree_mesh(rng, test_scene)) for _ in range(400)}
    assert len(train) > 50 and len(test) > 50 and train.isdisjoint(test)
    train = {vertices(random_drone(rng, train_scene).mesh) for _ in range(400)}
    test = {vertices(random_drone(rng, test_scene).mesh) for _ in range(400)}
    assert train.isdisjoint(test)
