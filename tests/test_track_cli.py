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
