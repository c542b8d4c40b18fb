"""Ground-truth-free outputs of a run, and a registered method run on an imported recording."""

import json

import numpy as np
import pytest

from skyscan.bench.cli import main
from skyscan.bench.interop import ros2
from skyscan.metrics.outputs import output_summary


def test_output_summary_by_hand():
    # two sequences: 3 frames at 0, 0.1, 0.2 s and 2 frames at 5.0, 5.1 s
    scores = [np.array([0.9, 0.1]), np.array([]), np.array([0.5, 0.6, 0.2]),  # seq a
              np.array([0.4]), np.array([0.7])]                                 # seq b
    tracks = [[np.array([1]), np.array([1, 2]), np.array([2])],
              [np.array([7]), np.array([])]]
    times = [np.array([0, 100, 200]) * 1_000_000, np.array([5000, 5100]) * 1_000_000]
    got = output_summary(scores, tracks, times, threshold=0.5)
    assert got["frames"] == 5
    assert got["detections_per_frame"] == pytest.approx(7 / 5)
    assert got["drone_detections_per_frame"] == pytest.approx(4 / 5)  # 0.9, 0.5, 0.6, 0.7
    assert got["tracks"] == 3                                           # 1 and 2 in a, 7 in b
    assert got["track_length_mean_s"] == pytest.approx((0.1 + 0.1 + 0.0) / 3)
    assert got["track_length_max_s"] == pytest.approx(0.1)
    assert output_summary(scores, tracks, times) == got  # 0.5 is the default threshold
    with pytest.raises(ValueError):  # a sequence's frames and its times must pair up
        output_summary(scores, [tracks[0][:2], tracks[1]], times)
    with pytest.raises(ValueError):  # and so must the sequences
        output_summary(scores, tracks, times[:1])


def test_no_tracks_and_no_frames():
    assert output_summary([], [], []) == {"frames": 0.0, "detections_per_frame": 0.0,
                                          "drone_detections_per_frame": 0.0, "tracks": 0.0,
                                          "track_length_mean_s": 0.0, "track_length_max_s": 0.0}
    assert output_summary([np.array([0.2])], [[np.array([], np.int64)]], [np.array([0])])["tracks"] == 0


def test_a_registered_method_runs_on_an_imported_recording(tiny_dataset, tmp_path, capsys):
    """Issue 12's acceptance: export a generated sequence to ROS 2, import it back as an unlabelled
    recording, run a method on it from the CLI and evaluate what needs no ground truth."""
    ros2.export_dataset(tiny_dataset, tmp_path / "bags")
    rec, run = tmp_path / "rec", tmp_path / "run"
    assert main(["import", "ros2", str(tmp_path / "bags" / "linear-00000"), "--topic", "/lidar/points",
                 "--out", str(rec)]) == 0
    assert main(["run", "rbnn-features", "--dataset", str(rec), "--train-dataset", str(tiny_dataset),
                 "--out", str(run)]) == 0
    assert main(["evaluate", str(run)]) == 0
    doc = json.loads((run / "metrics.json").read_text())
    for section in ("detection", "segmentation", "tracking"):
        assert doc[section]["available"] is False and "unlabelled" in doc[section]["reason"]
    frames = sum(1 for _ in __import__("skyscan").open(rec)["linear-00000"])
    assert doc["outputs"]["frames"]["value"] == frames == doc["timing"]["frames"]["value"]
    assert doc["outputs"]["detections_per_frame"]["value"] > 0


def test_fitting_on_an_unlabelled_recording_says_to_pass_a_labelled_one(tiny_dataset, tmp_path, capsys):
    """Without --train-dataset a run on an imported recording fits on it, which has no labels: the
    one error line says so, and no run folder is left behind."""
    ros2.export_dataset(tiny_dataset, tmp_path / "bags")
    rec, run = tmp_path / "rec", tmp_path / "run"
    assert main(["import", "ros2", str(tmp_path / "bags" / "linear-00000"), "--topic", "/lidar/points",
                 "--out", str(rec)]) == 0
    capsys.readouterr()
    assert main(["run", "rbnn-features", "--dataset", str(rec), "--out", str(run)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("skyscan run: error: ")
    assert f"{rec} is unlabelled" in err[0] and "--train-dataset" in err[0]
    assert not run.exists()


def test_the_fit_hint_names_a_missing_train_split(tiny_dataset):
    from skyscan.bench.run import nothing_to_fit_on
    from skyscan.format import Dataset

    ds = Dataset(tiny_dataset)
    assert nothing_to_fit_on(ds, ds.split("train")) == ""
    assert "has no train split" in nothing_to_fit_on(ds, []) and "--train-dataset" in nothing_to_fit_on(ds, [])
