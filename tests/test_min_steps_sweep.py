"""The script behind the README's min_steps table, end to end on tiny, and its one-line error."""

from __future__ import annotations

import json

from skyscan.bench.min_steps_sweep import main


def test_it_fits_without_and_with_the_floor_and_reports_both(tmp_path, capsys):
    config = tmp_path / "tiny0.yaml"
    config.write_text("preset: tiny\nname: tiny0\n")
    out = tmp_path / "rows.json"
    assert main([str(config), "--data-dir", str(tmp_path / "data"), "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())
    assert row["config"] == "tiny0" and (tmp_path / "data" / "tiny0" / "dataset.yaml").is_file()
    assert row["before"]["min_steps"] == 0 and row["before"]["epochs_trained"] == 3
    # tiny's few training drones give one batch an epoch: the floor trains 45 epochs of it
    assert row["after"]["min_steps"] == 45 and row["after"]["epochs_trained"] == 45
    printed = capsys.readouterr().out
    assert "tiny0      epochs 3 -> 45" in printed and "tiny (1) roc_auc:" in printed


def test_a_missing_config_is_one_line_before_any_other_is_generated(tmp_path, capsys):
    config = tmp_path / "tiny0.yaml"
    config.write_text("preset: tiny\nname: tiny0\n")
    assert main([str(config), str(tmp_path / "none.yaml"), "--data-dir", str(tmp_path / "data")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"min_steps_sweep: error: {tmp_path / 'none.yaml'}: no such config file"]
    assert not (tmp_path / "data").exists()
