"""The Ray executor gives byte-identical results to the local one (a real local Ray instance)."""

from __future__ import annotations

from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="the ray extra is part of the test extra")

from skyscan.bench.executors import LocalExecutor, RayExecutor, make_executor  # noqa: E402
from skyscan.bench.jobs import run_suite  # noqa: E402
from skyscan.bench.suites import load_suite  # noqa: E402
from skyscan.format import Dataset  # noqa: E402
from skyscan.generators.dataset import generate_dataset  # noqa: E402
from skyscan.generators.presets import resolve  # noqa: E402

from test_bench import _all_runs, write_suite  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted((root / "sequences").iterdir())}


def test_generate_and_bench_on_ray_match_local(local_ray, tmp_path: Path):
    cfg, preset = resolve("tiny")
    generate_dataset(cfg, tmp_path / "local", preset=preset, workers=2, executor=LocalExecutor())
    generate_dataset(cfg, tmp_path / "ray", preset=preset, workers=2, executor=RayExecutor())
    assert _files(tmp_path / "local") == _files(tmp_path / "ray")
    assert Dataset(tmp_path / "local").manifest == Dataset(tmp_path / "ray").manifest

    # the suite's dataset is reused from the Ray-generated one; local here runs its one worker in-process
    (tmp_path / "data").mkdir()
    (tmp_path / "ray").rename(tmp_path / "data" / "tiny-v1-s0")
    suite = load_suite(write_suite(tmp_path / "suite", shuffles=1), allow_unfrozen=True)
    for name, executor, workers in (("local", LocalExecutor(), 1), ("ray", RayExecutor(), 2)):
        statuses = run_suite(suite, tmp_path / f"bench-{name}", only=["grid-gauss"], executor=executor,
                             workers=workers, data_dir=tmp_path / "data", log=lambda s: None)
        assert all(s["status"] == "done" for s in statuses)
    a, b = _all_runs(tmp_path / "bench-local"), _all_runs(tmp_path / "bench-ray")
    assert len(a) == 2 and a == b  # predictions byte for byte, every non-timing metric equal


def test_executor_names():
    assert make_executor("local").name == "local" and make_executor("ray", "10.0.0.1:6379").address
    with pytest.raises(Exception, match="--address is for --executor ray"):
        make_executor("local", "x:1")


def _dies_on_two(job: int) -> int:
    import os
    import signal

    if job == 2:
        os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer does
    return job


def test_a_ray_worker_that_dies_is_one_error_naming_its_job(local_ray):
    """Ray's WorkerCrashedError was a traceback; the other jobs still end (Ray isolates them)."""
    import sys

    from ray import cloudpickle

    from skyscan.bench.executors import ExecutorError, run_jobs

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # Ray's workers cannot import tests/
    done = []
    try:
        with pytest.raises(ExecutorError, match=r"a worker process died \(killed by the system, out of "
                                                r"memory\?\) while one of these ran: job 2"):
            run_jobs(RayExecutor(), _dies_on_two, [1, 2, 3, 4], 2, lambda j, r: done.append(r),
                     in_flight_per_worker=1, name=lambda j: f"job {j}")
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert 2 not in done and 1 in done
