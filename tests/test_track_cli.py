"""The tracking CLI's error paths: one line, non-zero exit."""

from __future__ import annotations

from skyscan.bench.cli import main


def test_track_without_a_detector_says_so(tmp_path, capsys):
    assert main(["track", str(tmp_path), "--detector", str(tmp_path / "none.pt")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "none.pt" in err[0] and "--train" in err[0]


def test_track_rejects_a_malformed_param(tmp_path, capsys):
    ckpt = tmp_path / "d.pt"
    ckpt.write_bytes(b"")
    assert main(["track", str(tmp_path), "--detector", str(ckpt), "--param", "max_coast_s"]) == 1
    assert "KEY=VALUE" in capsys.readouterr().err


def test_perf_pipeline_needs_a_dataset_and_a_detector(capsys):
    assert main(["perf", "pipeline"]) == 1
    assert "--detector" in capsys.readouterr().err


def _no_training(monkeypatch):
    """Record calls to the detector's training instead of training (minutes in a real run)."""
    import skyscan.bench.track_protocol as tp

    calls = []
    monkeypatch.setattr(tp, "train_detector", lambda *a, **k: calls.append(a))
    return calls


def test_track_checks_methods_params_datasets_and_json_before_training(dataset, tmp_path, monkeypatch,
                                                                        capsys):
    calls = _no_training(monkeypatch)
    ckpt = str(tmp_path / "new.pt")  # missing: --train would train it first
    base = ["track", str(dataset), "--detector", ckpt, "--train", str(dataset)]
    cases = [
        (["--methods", "kf"], "unknown method 'kf'"),
        (["--param", "no_such_param=1"], "no_such_param"),
        (["--json", str(tmp_path / "absent" / "t.json")], "absent"),
        (["--param", "update_rate=2"], "update_rate must be a number in [0, 1], got 2"),
        (["--param", "voxel_m=0"], "voxel_m must be a number in (0, inf), got 0"),
        (["--param", "template_size_m=0.1"], "template_size_m (0.1 m) must be at least one voxel"),
    ]
    for extra, said in cases:
        assert main(base + extra) == 1, extra
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and said in err[0], (extra, err)
    assert main(["track", str(tmp_path / "nowhere"), "--detector", ckpt, "--train", str(dataset)]) == 1
    assert "nowhere" in capsys.readouterr().err
    assert main(["track", str(dataset), "--detector", ckpt, "--train", str(tmp_path / "nodata")]) == 1
    assert "nodata" in capsys.readouterr().err
    assert calls == []  # none of them got as far as training the detector



def test_track_scores_only_sequences_of_two_or_more_frames(tiny_dataset, tmp_path):
    """``tiny`` holds 4 single-frame scenes and one 5-frame flight: the protocol tracks the flight
    and counts the scenes as skipped (it used to stop at the first scene: one frame tells no time)."""
    from skyscan.bench.track_protocol import run_protocol, train_detector

    ckpt = train_detector(tiny_dataset, tmp_path / "det.pt", epochs=1, min_steps=0)
    res = run_protocol([tiny_dataset], ["rbnn-voxnet-kf"], ckpt, {})
    assert (res["sequences"], res["skipped_single_frame"]) == (1, 4)
    assert list(res["methods"]["rbnn-voxnet-kf"]["sequences"]) == [f"{tiny_dataset.name}/linear-00000"]


def test_track_refuses_single_frame_scenes_before_training(tmp_path, monkeypatch, capsys):
    from conftest import write_dataset

    calls = _no_training(monkeypatch)
    data = write_dataset(tmp_path / "scenes", n_sequences=2, n_frames=1)
    assert main(["track", str(data), "--detector", str(tmp_path / "d.pt"), "--train", str(data)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no sequence of two or more frames" in err[0] and "scenes" in err[0]
    assert calls == []


def test_track_table_keeps_every_column_apart():
    from skyscan.bench.track_protocol import COLUMNS, format_table

    res = {"methods": {"a-long-tracker-name-here": {"combined": {k: 123.456 for k in COLUMNS}},
                       "kf": {"combined": {k: float("nan") for k in COLUMNS}}}}
    head, *rows = format_table(res).splitlines()
    assert head.split() == ["method", *COLUMNS]
    assert rows[0].split() == ["a-long-tracker-name-here"] + ["123.456"] * len(COLUMNS)
    assert rows[1].split() == ["kf"] + ["nan"] * len(COLUMNS)


def test_track_keeps_apart_sequences_of_datasets_with_the_same_folder_name(tiny_dataset, tmp_path):
    """``a/data`` and ``b/data`` both hold ``linear-00000``: each keeps its own scores (keyed by
    folder name, they overwrote each other and one dataset's results were lost)."""
    import shutil

    from skyscan.bench.track_protocol import run_protocol, train_detector

    a, b = tmp_path / "a" / "data", tmp_path / "b" / "data"
    shutil.copytree(tiny_dataset, a)
    shutil.copytree(tiny_dataset, b)
    ckpt = train_detector(tiny_dataset, tmp_path / "det.pt", epochs=1, min_steps=0)
    res = run_protocol([a, b], ["rbnn-voxnet-kf"], ckpt, {})
    assert res["sequences"] == 2
    assert sorted(res["methods"]["rbnn-voxnet-kf"]["sequences"]) == [f"{a}/linear-00000", f"{b}/linear-00000"]


def test_track_refuses_a_dataset_or_a_method_given_twice_before_training(dataset, tmp_path, monkeypatch,
                                                                         capsys):
    calls = _no_training(monkeypatch)
    base = ["track", "--detector", str(tmp_path / "new.pt"), "--train", str(dataset)]
    assert main(base[:1] + [str(dataset), str(dataset)] + base[1:]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "given twice" in err[0] and str(dataset) in err[0]
    assert main(base[:1] + [str(dataset)] + base[1:] + ["--methods", "rbnn-voxnet-kf", "rbnn-voxnet-kf"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rbnn-voxnet-kf given twice" in err[0]
    assert calls == []


def test_a_mistyped_train_fails_even_where_the_checkpoint_exists(dataset, tmp_path, capsys):
    """With the checkpoint there, --train is not used; a mistyped one was silently ignored."""
    ckpt = tmp_path / "d.pt"
    ckpt.write_bytes(b"")
    assert main(["track", str(dataset), "--detector", str(ckpt), "--train", str(tmp_path / "nosuch")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{tmp_path / 'nosuch'}: no such dataset folder" in err[0], err
