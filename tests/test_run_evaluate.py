"""skyscan run and skyscan evaluate: run folders, predictions, timings, metrics.json."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from skyscan.bench.cli import main
from skyscan.bench.evaluate import DEFAULT_PROTOCOL, EvaluationError, evaluate_run
from skyscan.bench.records import EvalInputs, SequenceTruth
from skyscan.bench.run import RunError, RunExistsError, RunSpec, run_method
from skyscan.bench.sections import NotApplicable, detection_section, tracking_section
from skyscan.format import Dataset
from skyscan.format.predictions import read_predictions
from skyscan.taxonomy import DRONE_ID


def test_run_folder(tiny_dataset: Path, tmp_path: Path, test_methods):
    out = tmp_path / "run"
    rec = run_method(RunSpec("test-oracle", tiny_dataset, out, seed=3))
    ds = Dataset(tiny_dataset)
    test_ids = ds.split("test")
    assert rec["dataset"]["sequences"] == test_ids and rec["train"]["sequences"] == ds.split("train")
    doc = yaml.safe_load((out / "run.yaml").read_text())
    assert doc["method"]["name"] == "test-oracle" and doc["method"]["params"] == {"offset_m": 0.0, "invert": False,
                                                                                   "seed": 3}
    assert doc["seeds"]["method"] == 3 and doc["dataset"]["seed"] == 0
    assert len(doc["dataset"]["sha256"]) == 64 and doc["host"]["cpu_count"] >= 1
    assert doc["host"]["numeric_platform"].count("/") == 3  # which machine code made the floats
    assert len(doc["code"]["git_commit"]) == 40 and isinstance(doc["code"]["dirty"], bool)
    frames = {s.id: s.frames for s in ds.manifest.sequences}
    for sid in test_ids:
        info, results = read_predictions(out / "predictions" / f"{sid}.mcap")
        assert info.sequence_id == sid and len(results) == frames[sid]
    t = pd.read_csv(out / "timings.csv")
    assert len(t) == sum(frames[s] for s in test_ids)
    assert list(t.columns) == ["sequence", "frame", "timestamp_ns", "frame_s", "segment_s", "track_s"]
    assert (t["segment_s"] == 0.001).all() and (t["frame_s"] > 0).all()


def test_evaluate_oracle_scores_known_by_hand(tiny_dataset: Path, tmp_path: Path, test_methods):
    ds = Dataset(tiny_dataset)
    perfect, off = tmp_path / "perfect", tmp_path / "off"
    run_method(RunSpec("test-oracle", tiny_dataset, perfect))
    run_method(RunSpec("test-oracle", tiny_dataset, off, params={"offset_m": 2.0, "invert": True}))
    good = evaluate_run(perfect)
    # one sample per labelled object with points in each test frame; drones are those of class drone
    n_samples = n_drones = 0
    for sid in ds.split("test"):
        for f in ds.frames(sid):
            ids = np.unique(f.points.instance[f.points.instance > 0])
            n_samples += len(ids)
            n_drones += sum(f.points.class_id[f.points.instance == i][0] == DRONE_ID for i in ids)
    assert good["meta"]["inputs"]["samples"] == n_samples
    assert good["meta"]["inputs"]["drone_samples"] == n_drones > 0
    samples = pd.read_csv(perfect / "tables" / "samples.csv")
    assert (samples["is_drone"] == (samples["score"] == 1.0)).all() and (samples["purity"] == 1.0).all()
    # tracking: only the 5-frame 'linear' sequence counts; the oracle is on every drone every frame
    tr = good["tracking"]
    assert tr["sequences"]["value"] == 1
    assert tr["coverage"] == {"value": 1.0, "direction": "higher", "unit": "1",
                              "aggregation": tr["coverage"]["aggregation"]}
    assert tr["id_switches"]["value"] == 0 and tr["mota"]["value"] == 1.0
    assert tr["rmse_m"]["value"] == pytest.approx(0.0, abs=1e-6)
    # 2 m off with a 1 m threshold: nothing matches, every track is a false positive
    bad_doc = evaluate_run(off)
    bad = bad_doc["tracking"]
    assert bad["coverage"]["value"] == 0.0 and bad["mota"]["value"] == -1.0
    if importlib.util.find_spec("skyscan.metrics.detection") is not None:
        # detection: scores 1 on drones give a perfect ROC; the inverted oracle the worst
        det, worst = good["detection"], bad_doc["detection"]
        assert det["roc_auc"]["value"] == 1.0 and det["pr_auc"]["value"] == 1.0
        assert worst["roc_auc"]["value"] == 0.0
        assert det["drone_samples"]["value"] == n_drones and det["roc_auc"]["direction"] == "higher"
        assert good["curves"]["detection"]["roc"]["tpr"][-1] == 1.0
    else:
        assert good["detection"]["available"] is False
    # segmentation: clusters are the instances, so every instance with enough points matches
    seg = good["segmentation"]
    assert seg["pq"]["value"] == 1.0 and seg["under_rate"]["value"] == 0.0 and seg["over_rate"]["value"] == 0.0
    assert good["timing"]["frames"]["value"] == n_frames(ds) and good["timing"]["fps"]["direction"] == "higher"
    per_seq = pd.read_csv(perfect / "tables" / "tracking_per_sequence.csv")
    assert list(per_seq["sequence"]) == ["linear-00000"]
    doc = json.loads((perfect / "metrics.json").read_text())
    assert doc["meta"]["method"]["name"] == "test-oracle" and doc["meta"]["schema"] == "skyscan.metrics/1"
    traj = doc["curves"]["tracking"]["trajectory"]
    assert traj["sequence"] == "linear-00000" and len(traj["pred"]) == len(traj["gt"]) >= 1


def n_frames(ds: Dataset) -> int:
    frames = {s.id: s.frames for s in ds.manifest.sequences}
    return sum(frames[s] for s in ds.split("test"))


def test_a_detector_has_no_tracking_section(tiny_dataset: Path, tmp_path: Path):
    run_method(RunSpec("grid-gauss", tiny_dataset, tmp_path / "r"))
    doc = evaluate_run(tmp_path / "r")
    assert doc["tracking"]["available"] is False
    assert "reported no track" in doc["tracking"]["reason"]
    assert doc["meta"]["method"]["tracker"] is False
    assert doc["timing"]["segment_p50_ms"]["unit"] == "ms"


def test_failures_name_method_sequence_and_frame(tiny_dataset: Path, tmp_path: Path, test_methods):
    with pytest.raises(RunError, match=r"test-crashes on linear-00000 frame 2: step failed: RuntimeError: boom"):
        run_method(RunSpec("test-crashes", tiny_dataset, tmp_path / "a", test_sequences=("linear-00000",)))
    assert not (tmp_path / "a" / "run.yaml").exists()  # nothing that looks finished
    assert not list((tmp_path / "a" / "predictions").iterdir())
    with pytest.raises(RunError, match=r"cluster ids for \d+ points"):
        run_method(RunSpec("test-wrong-length", tiny_dataset, tmp_path / "b"))
    with pytest.raises(RunError, match="not a finished run"):
        evaluate_run(tmp_path / "a")


def _garble_first_frame_time(text: str) -> str:
    """timings.csv with its first row's frame_s replaced by '0.0@1' (whatever time was measured)."""
    lines = text.splitlines(keepends=True)
    head = lines[0].rstrip("\n").split(",")
    row = lines[1].rstrip("\n").split(",")
    row[head.index("frame_s")] = "0.0@1"
    return "".join(lines[:1] + [",".join(row) + "\n"] + lines[2:])


def test_a_damaged_run_folder_is_one_error_naming_its_file(tiny_dataset: Path, tmp_path: Path, test_methods):
    """Found by a fuzz of a run folder: run.yaml without a field evaluate reads was a KeyError, a
    timings.csv with a garbled number pandas' ValueError or ParserError."""
    import shutil

    run_method(RunSpec("test-oracle", tiny_dataset, tmp_path / "r"))
    evaluate_run(tmp_path / "r")
    cases = [("run.yaml", lambda t: t.replace("  seed: 0\n", "  sed: 0\n", 2),
              r"run.yaml: damaged or edited run record: no dataset.seed; rerun 'skyscan run'"),
             ("run.yaml", lambda t: t.replace("\n  sequences:\n", "\n  sequences: 3\n  old:\n", 1),
              r"run.yaml: damaged or edited run record: no dataset.sequences \(a list\)"),
             ("timings.csv", _garble_first_frame_time,
              r"timings.csv: damaged \(Unable to parse string '0.0@1' at position 0\); rerun 'skyscan run'"),
             ("timings.csv", lambda t: t.replace("\n", ",7,8\n", 3).replace(",7,8", "", 1),
              r"timings.csv: damaged \(rows with more fields than the header\)"),
             ("timings.csv", lambda t: t.replace("\n", ",7,8\n", 3),
              r"timings.csv: damaged \(columns sequence, frame, timestamp_ns, frame_s, segment_s, track_s, 7, 8, not "),
             ("timings.csv", lambda t: t.replace("timestamp_ns", "timestamp", 1),
              r"timings.csv: damaged \(columns sequence, frame, timestamp, frame_s"),
             ("timings.csv", lambda t: "\n".join(t.splitlines()[:2] + [",".join(t.splitlines()[2].split(",")[:3])]),
              r"timings.csv: damaged \(an empty frame_s in row 2\)"),
             ("timings.csv", lambda t: "", r"timings.csv: damaged \(No columns to parse from file\)")]
    for k, (name, damage, message) in enumerate(cases):
        run = tmp_path / f"r{k}"
        shutil.copytree(tmp_path / "r", run)
        (run / name).write_text(damage((run / name).read_text()))
        with pytest.raises((RunError, EvaluationError), match=message):
            evaluate_run(run)
    (run / "run.yaml").write_bytes(b"run_format: 1\nmethod: \xe6\n")
    with pytest.raises(RunError, match=r"run.yaml: not valid YAML \('utf-8' codec can't decode byte 0xe6"):
        evaluate_run(run)


def test_a_fit_is_cached_and_a_damaged_cache_is_fitted_again(tiny_dataset: Path, tmp_path: Path):
    """The bench's fit cache: the second run takes the fit, predicting the same bytes; a cache
    file that no longer loads is fitted again and rewritten, not a failed job."""
    cache = tmp_path / "models"
    runs = [tmp_path / f"r{k}" for k in range(3)]
    spec = lambda out: RunSpec("rbnn-features", tiny_dataset, out, fit_cache=cache)  # noqa: E731
    cached = []
    for k, out in enumerate(runs):
        if k == 2:
            (pkl,) = cache.glob("*.pkl")
            pkl.write_bytes(pkl.read_bytes()[:100])
        run_method(spec(out))
        cached.append(yaml.safe_load((out / "run.yaml").read_text())["train"]["fit_cached"])
    assert cached == [False, True, False]
    preds = [{p.name: p.read_bytes() for p in (out / "predictions").iterdir()} for out in runs]
    assert preds[0] == preds[1] == preds[2] and preds[0]
    run_method(spec(tmp_path / "r3"))  # rewritten whole: it loads again
    assert yaml.safe_load((tmp_path / "r3" / "run.yaml").read_text())["train"]["fit_cached"] is True


def test_a_run_folder_under_a_file_is_refused_before_the_fit(tiny_dataset: Path, tmp_path: Path, monkeypatch):
    """It failed when the predictions folder was made, after the fit (minutes for VoxNet)."""
    from skyscan.methods.pipelines import RbnnFeatures

    monkeypatch.setattr(RbnnFeatures, "fit", lambda self, frames: pytest.fail("the fit started"))
    (tmp_path / "afile").write_text("x")
    with pytest.raises(RunExistsError, match=r"afile/run: .*afile is a file, not a folder"):
        run_method(RunSpec("rbnn-features", tiny_dataset, tmp_path / "afile" / "run"))


def test_evaluate_refuses_another_dataset(tiny_dataset: Path, dataset: Path, tmp_path: Path, test_methods):
    run_method(RunSpec("test-oracle", tiny_dataset, tmp_path / "r"))
    with pytest.raises(EvaluationError, match="is not the dataset"):
        evaluate_run(tmp_path / "r", dataset=dataset)


def test_cli_run_and_evaluate(tiny_dataset: Path, tmp_path: Path, capsys):
    out = tmp_path / "run"
    argv = ["run", "grid-gauss", "--dataset", str(tiny_dataset), "--out", str(out), "--param", "cell_m=0.4"]
    assert main(argv) == 0
    assert yaml.safe_load((out / "run.yaml").read_text())["method"]["params"]["cell_m"] == 0.4
    assert main(argv) == 1
    assert "holds a finished run; pass --overwrite" in capsys.readouterr().err
    assert main(argv + ["--overwrite"]) == 0
    assert main(["evaluate", str(out)]) == 0
    assert "timing: frame_p50_ms" in capsys.readouterr().out
    (out / "notes.txt").write_text("mine")
    assert main(argv + ["--overwrite"]) == 1
    assert "not part of a skyscan run; refusing" in capsys.readouterr().err


def _truth(frames: int, drone: bool, tracks: int) -> SequenceTruth:
    gt = {"track_id": np.array([1]), "class_id": np.array([DRONE_ID if drone else 2]),
          "center_world": np.zeros((1, 3)), "num_points": np.array([20]), "range_m": np.array([10.0])}
    tr = {"track_id": np.arange(tracks), "position": np.zeros((tracks, 3)),
          "status": np.array(["confirmed"] * tracks)}
    return SequenceTruth("s", np.arange(frames, dtype=np.int64), [gt] * frames, [tr] * frames)


def _inputs(sequences, is_drone) -> EvalInputs:
    samples = pd.DataFrame({"is_drone": np.asarray(is_drone, bool), "score": np.linspace(0, 1, len(is_drone)),
                            "range_m": np.full(len(is_drone), 10.0)})
    return EvalInputs(samples, sequences, pd.DataFrame(), dict(DEFAULT_PROTOCOL))


def test_sections_say_why_they_do_not_apply():
    """Each reason names what is missing: a tracker that started no track is not called a detector,
    and a test set without multi-frame drone sequences is told apart from both."""
    no_tracks = tracking_section(_inputs([_truth(5, True, 0)], [True, False]))
    assert isinstance(no_tracks, NotApplicable)
    assert "reported no track" in no_tracks and " 1 sequences" in no_tracks
    single = tracking_section(_inputs([_truth(1, True, 1), _truth(4, False, 1)], [True, False]))
    assert isinstance(single, NotApplicable) and "two or more frames has a drone" in single
    declared = tracking_section(dataclasses.replace(_inputs([_truth(5, True, 0)], [True, False]), tracker=True))
    assert not isinstance(declared, NotApplicable)  # a declared tracker that started none scores 0
    assert declared.metrics["coverage"]["value"] == 0 and declared.metrics["sequences"]["value"] == 1
    one_class = detection_section(_inputs([], [False, False, False]))
    assert isinstance(one_class, NotApplicable)
    assert "3 predicted clusters" in one_class and "(0 drones)" in one_class
