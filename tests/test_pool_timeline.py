"""``skyscan perf pool`` (``bench/pool_timeline.py``): where a generate pool's wall time goes."""

from __future__ import annotations

import pytest

from skyscan.bench import pool_timeline
from skyscan.generators.presets import resolve


def _pass(wall, fork, finish, busy, sequences=10, per_sequence=0.005):
    return {"wall": wall, "fork": fork, "finish": finish, "busy": busy, "sequences": sequences,
            "per_sequence": per_sequence}


def test_the_figures_are_amdahl_over_the_two_passes():
    # two workers: pass 1 busy 3.0 + 3.2 s, pass 2 (warm) 2.6 + 2.6 s, so each worker's warm-up is
    # (6.2 - 5.2) / 2 = 0.5 s and the scenes 5.2 s; imports 0.2, fork 0.03, finish 0.08
    first = _pass(3.35, 0.03, 0.08, {11: 3.0, 12: 3.2})
    warm = _pass(2.75, 0.01, 0.07, {11: 2.6, 12: 2.6}, per_sequence=0.004)
    out = pool_timeline.figures(0.2, first, warm, 2)
    assert out["warmup_s"] == pytest.approx(0.5)
    assert out["scenes_s"] == pytest.approx(5.2)
    assert out["predicted_1_s"] == pytest.approx(0.2 + 0.5 + 5.2 + 0.08)  # 5.98
    assert out["predicted_w_s"] == pytest.approx(0.2 + 0.03 + 0.5 + 2.6 + 0.08)  # 3.41
    assert out["bound"] == pytest.approx(5.98 / 3.41)
    assert out["measured_w_s"] == pytest.approx(3.55)
    assert out["pool_loss_s"] == pytest.approx(3.55 - 3.41)
    assert out["busy_s"] == [3.0, 3.2]
    assert (out["sequence_ms_pass1"], out["sequence_ms_pass2"]) == (pytest.approx(5.0), pytest.approx(4.0))
    # a third worker splits the scenes three ways and pays the same warm-up
    three = pool_timeline.figures(0.2, _pass(3.35, 0.03, 0.08, {1: 2.0, 2: 2.1, 3: 2.1}),
                                  _pass(2.75, 0.01, 0.07, {1: 1.7, 2: 1.7, 3: 1.8}), 3)
    assert three["warmup_s"] == pytest.approx(1.0 / 3)
    assert three["predicted_w_s"] == pytest.approx(0.2 + 0.03 + 1.0 / 3 + 5.2 / 3 + 0.08)


def test_a_pass_is_read_off_its_batches():
    # worker 1 ran 3 sequences in 1.0-2.0 s and 1 in 2.0-2.9 s, worker 2 two in 1.1-2.5 s; the pass
    # ran 0.9-3.1 s: the first batch started 0.1 s in, the last ended 0.2 s before the end
    batches = [(1, 1.0, 2.0, 3), (2, 1.1, 2.5, 2), (1, 2.0, 2.9, 1)]
    got = pool_timeline.pass_figures(batches, 0.9, 3.1)
    assert got["wall"] == pytest.approx(2.2)
    assert got["fork"] == pytest.approx(0.1)
    assert got["finish"] == pytest.approx(0.2)
    assert got["busy"] == {1: pytest.approx(1.9), 2: pytest.approx(1.4)}
    assert got["sequences"] == 6
    assert got["per_sequence"] == pytest.approx(0.7)  # the median of 1/3, 0.7 and 0.9 s a sequence


def test_a_real_pool_writes_every_sequence_in_both_passes():
    out = pool_timeline.main("tiny", workers=2, repeat=1)
    total = sum(g.count for g in resolve("tiny")[0].groups)
    assert out["sequences"] == out["sequences_pass2"] == total == 5
    for key in ("imports_s", "fork_s", "scenes_s", "finish_s", "predicted_w_s", "measured_w_s"):
        assert out[key]["min"] > 0, key
    # two workers' busy time fits in twice their pass's own time; pass 1 lasts at least its fork
    # and its finish, and the whole run at least its imports and pass 1
    assert out["scenes_s"]["max"] <= 2 * out["generate_pass2_s"]["max"]
    assert out["fork_s"]["max"] + out["finish_s"]["max"] < out["generate_s"]["max"]
    assert out["measured_w_s"]["max"] == pytest.approx(out["imports_s"]["max"] + out["generate_s"]["max"])


def test_skyscan_perf_pool_prints_and_saves_the_figures(tmp_path, capsys):
    import json

    from skyscan.bench.cli import main

    out = tmp_path / "pool.json"
    assert main(["perf", "pool", "--preset", "tiny", "--repeat", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("perf pool (generate tiny with 2 workers") and "warmup_s" in text
    saved = json.loads(out.read_text())
    assert saved["preset"] == "tiny" and saved["workers"] == 2 and saved["sequences"] == 5
    assert set(saved["bound"]) == {"min", "median", "max"}
