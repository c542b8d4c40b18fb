"""skyscan bench and skyscan leaderboard: frozen suites, failures recorded, kill and resume."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from skyscan.bench.cli import main
from skyscan.bench.jobs import run_suite, shuffle_split
from skyscan.bench.leaderboard import write_leaderboard
from skyscan.bench.suites import FROZEN, SuiteError, load_suite, suite_names

TINY_SUITE = """\
suite: tinytest
version: 1
frozen: "2026-12-13"
description: A suite on the tiny preset, for tests.
datasets:
  tiny: {preset: tiny, dataset_version: "1", seeds: [0]}
methods: ["*"]
tasks:
  - name: main
    title: Tiny, held out
    train: {dataset: tiny, split: train}
    test: {dataset: tiny, split: test}
    columns: [tracking.coverage, tracking.mota, timing.frame_p50_ms]
    rank_by: tracking.coverage
  - name: shuf
    title: Tiny, shuffled
    train: {dataset: tiny, split: train}
    test: {dataset: tiny, split: test}
    shuffles: {count: SHUFFLES, test_fraction: 0.4, seed: 5}
    columns: [timing.fps]
    rank_by: timing.fps
"""


def write_suite(root: Path, shuffles: int = 2) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    path = root / "suite.yaml"
    path.write_text(TINY_SUITE.replace("SHUFFLES", str(shuffles)))
    return path


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("bench-data")


def test_published_suites_are_frozen():
    assert {"quick", "paper", "tracking", "range"} <= set(suite_names())
    for name in suite_names():
        loaded = load_suite(name)
        assert loaded.frozen and FROZEN[(loaded.suite.suite, loaded.suite.version)] == loaded.sha256


def test_an_edited_suite_is_refused(tmp_path: Path, monkeypatch):
    path = write_suite(tmp_path)
    with pytest.raises(SuiteError, match="not a frozen suite; pass --unfrozen"):
        load_suite(path)
    monkeypatch.setitem(FROZEN, ("tinytest", 1), load_suite(path, allow_unfrozen=True).sha256)
    assert load_suite(path).frozen
    path.write_text(path.read_text().replace("seed: 5", "seed: 6"))
    with pytest.raises(SuiteError, match="edited after it was frozen"):
        load_suite(path)


@pytest.mark.parametrize("change, message", [
    (("rank_by: timing.fps", "rank_by: timing.p50"), "rank_by 'timing.p50' is not one of its columns"),
    (("title: Tiny, shuffled", "titel: x"), "unknown key 'tasks\\[1\\].titel'"),
    (("test: {dataset: tiny, split: test}\n    shuffles", "test: {dataset: other}\n    shuffles"),
     "names dataset 'other'"),
    (("test_fraction: 0.4", "test_fraction: 1.5"), "test_fraction must be in"),
    (("preset: tiny", "preset: tiyn"), "datasets.tiny: unknown preset 'tiyn'; presets: canopy-pass, "),
    (("timing.fps", "timng.fps"), "column 'timng.fps' names no section of metrics.json \\(sections: detection, "),
])
def test_suite_mistakes_are_one_clear_error(tmp_path: Path, change, message):
    path = write_suite(tmp_path)
    path.write_text(path.read_text().replace(*change))
    with pytest.raises(SuiteError, match=message):
        load_suite(path, allow_unfrozen=True)


def test_shuffles_partition_the_pool():
    pool = [f"s{i}" for i in range(10)]
    splits = [shuffle_split(pool, 0.3, 7, k) for k in range(3)]
    for train, test in splits:
        assert len(test) == 3 and sorted(train + test) == sorted(pool) and not set(train) & set(test)
    assert splits[0] != splits[1]
    assert shuffle_split(pool, 0.3, 7, 1) == splits[1]


def test_failures_are_recorded_and_the_rest_go_on(tmp_path: Path, data_dir: Path, test_methods, capsys):
    loaded = load_suite(write_suite(tmp_path / "suite"), allow_unfrozen=True)
    out = tmp_path / "results"
    statuses = run_suite(loaded, out, only=["test-oracle", "test-crashes", "grid-gauss"], workers=1,
                         data_dir=data_dir, log=lambda s: None)
    by = {(s["task"], s["method"], s["run"]): s for s in statuses}
    assert len(statuses) == 3 * 3  # 3 methods x (1 held-out run + 2 shuffles)
    crash = by[("main", "test-crashes", "s0")]
    assert crash["status"] == "failed" and "RuntimeError: boom" in crash["error"]
    assert by[("main", "test-oracle", "s0")]["status"] == "done"
    assert json.loads((out / "runs/main/test-crashes/s0/job.json").read_text())["status"] == "failed"

    lb = tmp_path / "lb"
    assert main(["leaderboard", str(out), "--out", str(lb)]) == 0
    printed = capsys.readouterr().out
    assert "| 1 | test-oracle | 1/1 | 1.0000 |" in printed and str((lb / "index.html").resolve()) in printed
    readme = (lb / "README.md").read_text()
    assert "coverage ↑" in readme and "frame_p50_ms [ms] ↓" in readme
    assert "**test-crashes failed**: `RunError: test-crashes on" in readme
    # a `*` suite run for three methods: the command to get these rows back names them
    assert ("Regenerate with `skyscan bench tinytest --out DIR --methods grid-gauss test-crashes "
            "test-oracle` and `skyscan leaderboard DIR --out leaderboards/tinytest`") in readme
    res = json.loads((lb / "results.json").read_text())
    main_task = res["tasks"][0]
    assert main_task["columns"] == ["rank", "method", "tracking.coverage", "tracking.mota", "timing.frame_p50_ms"]
    ranked = [(r["rank"], r["method"]) for r in main_task["rows"]]
    assert ranked[0] == (1, "test-oracle")  # coverage 1.0; the others have no tracks (or failed)
    assert {m for _, m in ranked[1:]} == {"grid-gauss", "test-crashes"} and ranked[1][0] is None
    oracle_fps = res["tasks"][1]["rows"]
    assert all(list(r["values"]) == ["timing.fps"] for r in oracle_fps)
    two = next(r for r in oracle_fps if r["method"] == "test-oracle")["values"]["timing.fps"]
    assert two["n"] == 2 and two["interval_95"] is not None and two["direction"] == "higher"
    meta = json.loads((lb / "meta.json").read_text())
    assert meta["datasets"][0]["name"] == "tiny" and len(meta["datasets"][0]["sha256"]) == 64
    assert meta["hardware"][0]["cpu_count"] >= 1
    first, last = meta["runs_finished"]
    assert first <= last and f"- runs finished {first} – {last} (UTC)" in readme
    assert main(["leaderboard", str(out), "--out", str(lb)]) == 0  # published again over itself
    assert (lb / "README.md").read_text() == readme

    # a misspelt metric is one error at leaderboard time, not a column of dashes
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    (bad / "suite.yaml").write_text((bad / "suite.yaml").read_text().replace("tracking.mota", "tracking.mot_a"))
    assert main(["leaderboard", str(bad), "--out", str(tmp_path / "lb2")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "task main: column 'tracking.mot_a' is in no run's metrics.json" in err[0], err
    assert "its tracking metrics are " in err[0] and " mota," in err[0] and not (tmp_path / "lb2").exists()
    # a section no run scored stays a column of dashes: grid-gauss alone reports no track
    alone = tmp_path / "alone"
    shutil.copytree(out, alone)
    for task in ("main", "shuf"):
        for m in ("test-oracle", "test-crashes"):
            shutil.rmtree(alone / "runs" / task / m)
    assert main(["leaderboard", str(alone), "--out", str(tmp_path / "lb3")]) == 0
    row = json.loads((tmp_path / "lb3" / "results.json").read_text())["tasks"][0]["rows"][0]
    assert row["method"] == "grid-gauss" and row["values"]["tracking.mota"]["mean"] is None


def test_a_file_as_the_results_folder_is_one_error(tmp_path: Path, data_dir: Path):
    (tmp_path / "results").write_text("not a folder")
    with pytest.raises(SuiteError, match="is a file, not a results folder"):
        run_suite(load_suite(write_suite(tmp_path / "suite"), allow_unfrozen=True), tmp_path / "results",
                  workers=1, data_dir=data_dir)


def _comparable(run_dir: Path) -> dict:
    """What must not change between two runs of the same job: predictions bytes and non-timing metrics."""
    m = json.loads((run_dir / "metrics.json").read_text())
    preds = {p.name: p.read_bytes() for p in sorted((run_dir / "predictions").iterdir())}
    return {"predictions": preds,
            "metrics": {k: v for k, v in m.items() if k not in ("meta", "timing", "curves")},
            "curves": {k: v for k, v in m["curves"].items() if k != "timing"}}


def _all_runs(out: Path) -> dict:
    return {str(p.parent.relative_to(out)): _comparable(p.parent) for p in sorted(out.glob("runs/*/*/*/job.json"))}


def test_killed_bench_resumes_to_the_same_results(tmp_path: Path, data_dir: Path):
    suite = write_suite(tmp_path / "suite", shuffles=3)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "skyscan.bench.cli", "bench", str(suite), "--out", str(out), "--unfrozen",
           "--methods", "grid-gauss", "--workers", "1", "--data-dir", str(data_dir)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list(out.glob("runs/*/*/*/job.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(list(out.glob("runs/*/*/*/job.json")))
    assert 1 <= finished < 4, "the kill should land mid-suite"
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{finished} already finished" in done.stderr
    fresh = tmp_path / "fresh"
    run_suite(load_suite(suite, allow_unfrozen=True), fresh, only=["grid-gauss"], workers=1,
              data_dir=data_dir, log=lambda s: None)
    a, b = _all_runs(out), _all_runs(fresh)
    assert len(a) == 4 and a.keys() == b.keys()
    for key in a:
        assert a[key] == b[key], key
    # a rerun of a complete suite does nothing
    lines = []
    run_suite(load_suite(suite, allow_unfrozen=True), out, only=["grid-gauss"], workers=1,
              data_dir=data_dir, log=lines.append)
    assert any("4 already finished" in line for line in lines)


def test_a_damaged_record_is_one_error_and_the_bench_redoes_its_job(tmp_path: Path, data_dir: Path, capsys):
    """A job.json or metrics.json that a disk fault or an edit broke: the leaderboard names it and
    says what to do, and rerunning the bench runs that job (and only it) again."""
    suite = write_suite(tmp_path / "suite", shuffles=1)
    out = tmp_path / "results"
    run = lambda: run_suite(load_suite(suite, allow_unfrozen=True), out, only=["grid-gauss"],  # noqa: E731
                            workers=1, data_dir=data_dir, log=lines.append)
    lines: list[str] = []
    run()
    before = _all_runs(out)
    job, metrics = out / "runs/main/grid-gauss/s0/job.json", out / "runs/shuf/grid-gauss/s0-shuffle00/metrics.json"
    intact = job.read_text()
    for path, damage in ((job, intact[:40]), (metrics, "[1, 2]")):
        job.write_text(intact)
        path.write_text(damage)
        assert main(["leaderboard", str(out), "--out", str(tmp_path / "lb")]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"skyscan leaderboard: error: {path}: damaged, "), err
        assert err[0].endswith("rerun the same skyscan bench command on the folder: it runs that job again")
    job.write_text(intact[:40])
    lines.clear()
    run()
    assert sum("damaged" in line and "running the job again" in line for line in lines) == 2, lines
    assert any("2 jobs for 1 methods, 0 already finished" in line for line in lines), lines
    assert _all_runs(out) == before
    assert main(["leaderboard", str(out), "--out", str(tmp_path / "lb")]) == 0
    # the suite's own record is not guessed at: one error, restore it or use a new folder
    (out / "suite.json").write_text("{")
    with pytest.raises(SuiteError, match=r"suite.json: damaged, not valid JSON .*restore it, or run skyscan bench into a new folder"):
        run()


def test_a_damaged_dataset_is_not_reused_and_the_error_says_what_to_do(tmp_path: Path):
    suite = write_suite(tmp_path / "suite", shuffles=1)
    data = tmp_path / "data"
    run = lambda out: run_suite(load_suite(suite, allow_unfrozen=True), out, only=["grid-gauss"],  # noqa: E731
                                workers=1, data_dir=data, tasks=["main"], log=lambda s: None)
    run(tmp_path / "a")
    (ds,) = data.iterdir()
    victim = sorted((ds / "sequences").iterdir())[0]
    raw = bytearray(victim.read_bytes())
    raw[len(raw) // 2] ^= 1
    victim.write_bytes(bytes(raw))
    with pytest.raises(SuiteError, match=rf"{victim.name}: sha256 .* does not match the manifest's .*; the bench "
                                         rf"does not reuse damaged data: delete {ds} and rerun"):
        run(tmp_path / "b")


def test_results_folder_of_another_suite_is_refused(tmp_path: Path, data_dir: Path):
    suite = write_suite(tmp_path / "suite")
    out = tmp_path / "results"
    out.mkdir()
    (out / "suite.json").write_text(json.dumps({"suite": "other", "version": 1, "sha256": "x", "frozen": True}))
    with pytest.raises(SuiteError, match="holds results of another suite"):
        run_suite(load_suite(suite, allow_unfrozen=True), out, workers=1, data_dir=data_dir)
    shutil.rmtree(out)


def test_two_benches_never_share_a_folder(tmp_path: Path, data_dir: Path):
    import fcntl

    suite = write_suite(tmp_path / "suite")
    out = tmp_path / "results"
    out.mkdir()
    with open(out / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(SuiteError, match="another 'skyscan bench' is running"):
            run_suite(load_suite(suite, allow_unfrozen=True), out, workers=1, data_dir=data_dir)


def test_tasks_select_part_of_a_suite(tmp_path: Path, data_dir: Path):
    loaded = load_suite(write_suite(tmp_path / "suite"), allow_unfrozen=True)
    with pytest.raises(SuiteError, match="has no task nope; tasks: main, shuf"):
        run_suite(loaded, tmp_path / "r", tasks=["nope"], workers=1, data_dir=data_dir)
    statuses = run_suite(loaded, tmp_path / "r", only=["grid-gauss"], tasks=["main"], workers=1,
                         data_dir=data_dir, log=lambda s: None)
    assert [(s["task"], s["run"]) for s in statuses] == [("main", "s0")]
    assert "Not run in these results." in (write_leaderboard(tmp_path / "r", tmp_path / "lb") and
                                           (tmp_path / "lb" / "README.md").read_text())
    assert ("`skyscan bench tinytest --out DIR --methods grid-gauss --tasks main`"
            in (tmp_path / "lb" / "README.md").read_text())
    # a suite that lists exactly the methods run needs no --methods
    listed = tmp_path / "listed"
    shutil.copytree(tmp_path / "r", listed)
    (listed / "suite.yaml").write_text((listed / "suite.yaml").read_text().replace(
        'methods: ["*"]', 'methods: ["grid-gauss"]'))
    write_leaderboard(listed, tmp_path / "lb-listed")
    assert "`skyscan bench tinytest --out DIR --tasks main`" in (tmp_path / "lb-listed" / "README.md").read_text()


def test_unknown_methods_fail_before_any_dataset_is_generated(tmp_path: Path):
    """A misspelt --methods is refused at once, not after generating the suite's datasets."""
    loaded = load_suite(write_suite(tmp_path / "suite"), allow_unfrozen=True)
    data = tmp_path / "data"
    with pytest.raises(SuiteError, match="unknown method.*nosuch; registered: .*rbnn-voxnet"):
        run_suite(loaded, tmp_path / "results", only=["nosuch"], workers=1, data_dir=data)
    assert not data.exists() or not any(data.iterdir())


def _dies_on_two(job: int) -> int:
    if job == 2:
        os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer does
    return job


def test_a_worker_that_dies_is_one_error_naming_its_job():
    """It was concurrent.futures' BrokenProcessPool traceback; the bench adds that finished jobs
    are kept (they are: each writes its job.json as it ends)."""
    from skyscan.bench.executors import ExecutorError, LocalExecutor, run_jobs

    done = []
    with pytest.raises(ExecutorError, match=r"a worker process died \(killed by the system, out of memory\?\) "
                                            r"while one of these ran: (job \d, )*job 2(, job \d)*$"):
        run_jobs(LocalExecutor("fork"), _dies_on_two, [1, 2, 3, 4], 2, lambda j, r: done.append(r),
                 in_flight_per_worker=1, name=lambda j: f"job {j}")
    assert 2 not in done


def test_a_record_that_parses_but_is_not_one_is_damaged_too(tmp_path: Path, data_dir: Path, capsys):
    """Valid JSON without what the bench and the report read: a job.json with no status is run
    again; a metrics.json with no meta is one line from the leaderboard."""
    suite = write_suite(tmp_path / "suite", shuffles=1)
    out = tmp_path / "results"
    lines: list[str] = []
    run = lambda: run_suite(load_suite(suite, allow_unfrozen=True), out, only=["grid-gauss"],  # noqa: E731
                            tasks=["main"], workers=1, data_dir=data_dir, log=lines.append)
    run()
    job, metrics = out / "runs/main/grid-gauss/s0/job.json", out / "runs/main/grid-gauss/s0/metrics.json"
    metrics.write_text("{}")
    assert main(["leaderboard", str(out), "--out", str(tmp_path / "lb")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"skyscan leaderboard: error: {metrics}: damaged, its meta lacks 'meta'; rerun the same "
                   "skyscan bench command on the folder: it runs that job again"], err
    job.write_text('{"task": "main"}')
    lines.clear()
    run()
    assert any(f"{job}: damaged, status None; running the job again" in line for line in lines), lines
    assert main(["leaderboard", str(out), "--out", str(tmp_path / "lb")]) == 0


def test_a_cell_is_the_mean_over_runs_with_a_student_t_interval():
    """Two or more runs: the mean and the 95 % half-width t(0.975, n - 1) s / sqrt(n) (t = 12.706
    for 2 runs, 4.303 for 3); one run: its own interval's half-width where it has one (a
    bootstrap), else none; missing and non-finite values are not runs."""
    from skyscan.bench.leaderboard import summarize

    assert summarize([1.0, 3.0], None) == pytest.approx((2.0, 12.7062047))
    assert summarize([1.0, None, 2.0, float("nan"), 3.0], [0.0, 9.0]) == pytest.approx((2.0, 4.3026527 / 3 ** 0.5))
    assert summarize([0.5], [0.4, 0.7]) == pytest.approx((0.5, 0.15))
    assert summarize([0.5], None) == (0.5, None) and summarize([0.5], [None, None]) == (0.5, None)
    assert summarize([None, float("inf")], [0.0, 1.0]) == (None, None)
