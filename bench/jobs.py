"""``skyscan bench SUITE --out DIR``: a frozen suite's datasets, runs and evaluations, resumable.

The results folder::

    DIR/suite.yaml                 the suite file that ran (its sha256 in DIR/suite.json)
    DIR/datasets/<preset>-v<version>-s<seed>/   generated, or reused when already complete
    DIR/models/<key>.pkl           fitted methods, shared by tasks that train alike
    DIR/runs/<task>/<method>/<run>/   a run folder + metrics.json + job.json

One job = fit, run and evaluate one method on one run of one task. A job writes ``job.json``
(``done`` or ``failed`` with the error) as its very last step, so on a rerun every job with a
``job.json`` is skipped and any other is redone from scratch: killing ``bench`` at any moment and
rerunning it completes the suite with the same results. A method that raises is recorded as failed
and the other jobs go on.
"""

from __future__ import annotations

import fcntl
import json
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skyscan.config import to_dict
from skyscan.errors import FormatError
from skyscan.format import MANIFEST_NAME, Dataset, load_manifest
from skyscan.format.atomic import write_text
from skyscan.registry import methods as registry

from ..generators.dataset import generate_dataset
from ..generators.presets import resolve
from .evaluate import evaluate_run
from .executors import Executor, ExecutorError, run_jobs
from .plain import plain, read_json
from .run import RunSpec, clear_run, run_method
from .suites import LoadedSuite, SplitSpec, Suite, SuiteError, TaskSpec

JOB_FILE = "job.json"
#: What to do about a damaged record: a job's is redone (:func:`_finished`), the suite's is not.
REDO_HINT = "rerun the same skyscan bench command on the folder: it runs that job again"
SUITE_RECORD_HINT = ("it records which suite the folder holds: restore it, or run skyscan bench "
                     "into a new folder")


@dataclass(frozen=True)
class Job:
    """One method on one run of one task."""

    task: str
    method: str
    run: str
    spec: RunSpec


def dataset_dir(data_dir: Path, preset: str, version: str, seed: int) -> Path:
    return Path(data_dir) / f"{preset}-v{version}-s{seed}"


def prepare_dataset(data_dir: Path, preset: str, version: str, seed: int, executor: Executor | None,
                    workers: int | None, log: Callable[[str], None]) -> Path:
    """Generate the dataset (preset, version, seed), or reuse it when it is there and complete."""
    cfg, preset_name = resolve(preset, seed=seed)
    if cfg.dataset_version != version:
        raise SuiteError(f"the suite pins dataset {preset} version {version}, but the preset now "
                         f"generates version {cfg.dataset_version}; the suite needs a new version")
    out = dataset_dir(data_dir, preset, version, seed)
    if (out / MANIFEST_NAME).is_file():
        m = load_manifest(out)
        if m.config != to_dict(cfg) or m.seed != seed:
            raise SuiteError(f"{out}: holds another config of {preset} (seed {m.seed}); move it away")
        try:
            Dataset(out).verify_checksums()  # never reuse damaged data
        except FormatError as e:
            raise SuiteError(f"{e}; the bench does not reuse damaged data: delete {out} and rerun, "
                             "and it is generated again") from None
        log(f"reuse   {out}")
        return out
    mode = "resume" if out.exists() and any(out.iterdir()) else "new"
    log(f"generate {out} ({mode})")
    generate_dataset(cfg, out, preset=preset_name, mode=mode, workers=workers, executor=executor)
    return out


def split_ids(ds: Dataset, part: SplitSpec) -> list[str]:
    ids = ds.sequence_ids if part.split == "all" else ds.split(part.split)
    if part.groups:
        ids = [s for s in ids if any(s.startswith(f"{g}-") for g in part.groups)]
    return ids


def shuffle_split(pool: list[str], test_fraction: float, seed: int, k: int) -> tuple[list[str], list[str]]:
    """Shuffle ``k`` of the pooled sequences: (train, test), each in the pool's order."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))
    perm = rng.permutation(len(pool))
    n_test = int(round(test_fraction * len(pool)))
    test = sorted(perm[:n_test])
    train = sorted(perm[n_test:])
    return [pool[i] for i in train], [pool[i] for i in test]


def plan_jobs(suite: Suite, method_names: list[str], datasets: dict[tuple[str, int], Path],
              out: Path, tasks: list[str] | None = None) -> list[Job]:
    """Every job of the suite (of ``tasks`` only, if given), task by task, so that later tasks find
    the fits of earlier ones cached."""
    protocol = to_dict(suite.protocol)
    jobs = []
    for task in suite.tasks:
        if tasks and task.name not in tasks:
            continue
        for name in method_names:
            for run_name, spec_kw in _task_runs(suite, task, datasets):
                run_dir = out / "runs" / task.name / name / run_name
                spec = RunSpec(method=name, out=run_dir, seed=suite.method_seed,
                               protocol=protocol | {"suite": suite.suite, "suite_version": suite.version,
                                                    "task": task.name, "run": run_name},
                               fit_cache=out / "models", **spec_kw)
                jobs.append(Job(task.name, name, run_name, spec))
    return jobs


def _task_runs(suite: Suite, task: TaskSpec, datasets: dict[tuple[str, int], Path]):
    """(run name, RunSpec keywords) of every run of a task: one per test seed and shuffle."""
    train_seeds = suite.datasets[task.train.dataset].seeds
    for i, seed in enumerate(suite.datasets[task.test.dataset].seeds):
        test_path = datasets[(task.test.dataset, seed)]
        # a training dataset with as many seeds pairs them; otherwise its first seed trains all
        train_seed = train_seeds[i] if len(train_seeds) == len(suite.datasets[task.test.dataset].seeds) \
            else train_seeds[0]
        train_path = datasets[(task.train.dataset, train_seed)]
        test_ds, train_ds = Dataset(test_path), Dataset(train_path)
        if task.shuffles is None:
            yield f"s{seed}", {"dataset": test_path, "train_dataset": train_path,
                               "test_sequences": tuple(split_ids(test_ds, task.test)),
                               "train_sequences": tuple(split_ids(train_ds, task.train))}
            continue
        if train_path != test_path:
            raise SuiteError(f"task {task.name}: shuffles pool one dataset's train and test sequences; "
                             "train and test must name the same dataset")
        pool = sorted(set(split_ids(train_ds, task.train)) | set(split_ids(test_ds, task.test)),
                      key=test_ds.sequence_ids.index)
        for k in range(task.shuffles.count):
            train, test = shuffle_split(pool, task.shuffles.test_fraction, task.shuffles.seed, k)
            yield f"s{seed}-shuffle{k:02d}", {"dataset": test_path, "train_dataset": train_path,
                                              "test_sequences": tuple(test), "train_sequences": tuple(train)}


def execute_job(job: Job) -> dict:
    """Fit, run and evaluate one job; never raises for a method's fault (it is recorded)."""
    t0 = time.perf_counter()
    status: dict = {"task": job.task, "method": job.method, "run": job.run}
    try:
        run_method(job.spec)
        metrics = evaluate_run(job.spec.out)
        status |= {"status": "done", "metrics": "metrics.json",
                   "sections": [k for k, v in metrics.items() if k not in ("meta", "curves")
                                and v.get("available", True)]}
    except Exception as e:  # the method's (or its data's) fault: record it, let the others go on
        keep = {p.name for p in job.spec.out.iterdir()} if job.spec.out.exists() else set()
        status |= {"status": "failed", "error": f"{type(e).__name__}: {e}",
                   "traceback": traceback.format_exc(limit=8), "left": sorted(keep)}
    status["seconds"] = round(time.perf_counter() - t0, 2)
    job.spec.out.mkdir(parents=True, exist_ok=True)
    write_text(job.spec.out / JOB_FILE, json.dumps(status, indent=1) + "\n")
    return status


def _finished(run_dir: Path, log: Callable[[str], None]) -> dict | None:
    """The status of a finished job, or None to run it (again): not finished, or its record is
    damaged (a disk fault, an edit), which is said and redone rather than failing the bench."""
    done = run_dir / JOB_FILE
    if not done.is_file():
        return None
    try:
        status = read_json(done, SuiteError)
        if status.get("status") not in ("done", "failed"):
            raise SuiteError(f"{done}: damaged, status {status.get('status')!r}")
        if status["status"] == "done":
            read_json(run_dir / "metrics.json", SuiteError)  # what the leaderboard reads
    except (SuiteError, OSError) as e:
        log(f"{e}; running the job again")
        return None
    return status


def run_suite(loaded: LoadedSuite, out: Path, *, only: list[str] | None = None,
              executor: Executor | None = None, workers: int | None = None,
              data_dir: Path | None = None, log: Callable[[str], None] | None = None,
              tasks: list[str] | None = None) -> list[dict]:
    """Run (or resume) every job of a suite (of ``tasks`` only) into ``out``; return the statuses."""
    log = log or (lambda s: print(s, file=sys.stderr))
    suite = loaded.suite
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SuiteError(f"--out {out}: is a file, not a results folder")
    out.mkdir(parents=True, exist_ok=True)
    with _exclusive(out):
        return _run_suite(loaded, suite, out, only, executor, workers, data_dir, log, tasks)


@contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Hold ``out/.lock`` for the whole run: two benches must never share a results folder."""
    with open(out / ".lock", "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SuiteError(f"{out}: another 'skyscan bench' is running on this folder") from None
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _run_suite(loaded: LoadedSuite, suite: Suite, out: Path, only: list[str] | None,
               executor: Executor | None, workers: int | None, data_dir: Path | None,
               log: Callable[[str], None], tasks: list[str] | None) -> list[dict]:
    unknown = sorted(set(tasks or []) - {t.name for t in suite.tasks})
    if unknown:
        raise SuiteError(f"suite {suite.suite} has no task {', '.join(unknown)}; tasks: "
                         f"{', '.join(t.name for t in suite.tasks)}")
    # the methods first: a misspelt --methods fails before minutes of generating datasets
    names = suite.select_methods(registry.names(), only)
    if not names:
        raise SuiteError(f"suite {suite.suite} matches no registered method (patterns "
                         f"{', '.join(suite.methods)}); see 'skyscan methods'")
    previous = out / "suite.json"
    record = {"suite": suite.suite, "version": suite.version, "sha256": loaded.sha256,
              "frozen": loaded.frozen}
    if previous.is_file() and read_json(previous, SuiteError, SUITE_RECORD_HINT) != record:
        raise SuiteError(f"{out}: holds results of another suite ({previous.read_text().strip()}); "
                         "use another --out")
    shutil.copyfile(loaded.path, out / "suite.yaml")
    write_text(previous, json.dumps(record, indent=1) + "\n")

    # 1. datasets
    data_dir = Path(data_dir) if data_dir else out / "datasets"
    needed = {p.dataset for t in suite.tasks if not tasks or t.name in tasks for p in (t.train, t.test)}
    datasets = {}
    for name, d in suite.datasets.items():
        if name not in needed:
            continue
        for seed in d.seeds:
            datasets[(name, seed)] = prepare_dataset(data_dir, d.preset, d.dataset_version, seed,
                                                     executor, workers, log)
    # 2. jobs, skipping finished ones
    jobs = plan_jobs(suite, names, datasets, out, tasks)
    statuses: dict[Path, dict] = {}
    todo = []
    for job in jobs:
        status = _finished(job.spec.out, log)
        if status is not None:
            statuses[job.spec.out] = status
        else:
            clear_run(job.spec.out)
            todo.append(job)
    log(f"suite {suite.suite} v{suite.version}: {len(jobs)} jobs for {len(names)} methods, "
        f"{len(jobs) - len(todo)} already finished")

    def on_done(job: Job, status: dict) -> None:
        statuses[job.spec.out] = status
        note = status["status"] if status["status"] == "done" else f"FAILED ({status['error'][:120]})"
        log(f"[{len(statuses)}/{len(jobs)}] {job.task} {job.method} {job.run}: {note} "
            f"in {status['seconds']:.1f} s")

    try:
        run_jobs(executor, execute_job, todo, workers, on_done, in_flight_per_worker=1,
                 name=lambda j: f"{j.task} {j.method} {j.run}")
    except ExecutorError as e:
        raise SuiteError(f"{e}; the jobs finished so far are kept: rerun the same command to do the "
                         "rest") from None
    return [plain(statuses[j.spec.out]) for j in jobs]
