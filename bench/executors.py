"""Executors: where ``generate`` and ``bench`` run their jobs — a local process pool or Ray.

Both hand out a *pool*, a context manager with ``submit(fn, *args) -> concurrent.futures.Future``,
so callers (the dataset generator, the suite runner) are written once. Every job is a pure function
of its arguments (seeds included) that writes its own files, so the results do not depend on the
executor, the worker count or the order in which jobs finish.

Each worker runs one BLAS/OpenMP/torch thread: the jobs are the parallelism, and nested thread
pools on a small machine only fight for its cores.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any, Protocol

from skyscan.errors import SkyscanError

#: Environment of a worker: one thread for every numerical library.
SINGLE_THREAD_ENV = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                      "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")}


class ExecutorError(SkyscanError):
    """An executor cannot start (Ray not installed, cluster unreachable)."""


def single_thread() -> None:
    """Limit this process to one thread per numerical library (a pool worker's initializer)."""
    os.environ.update(SINGLE_THREAD_ENV)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    import sys

    if "torch" in sys.modules:  # only where a job already imported it; never import it for nothing
        sys.modules["torch"].set_num_threads(1)


def _call_single_thread(fn: Callable, *args: Any) -> Any:
    single_thread()
    return fn(*args)


class Pool(Protocol):
    def submit(self, fn: Callable, *args: Any) -> Future: ...


class Executor(Protocol):
    """Something that opens a pool of ``workers`` for a batch of jobs."""

    name: str
    #: What a pool's futures raise when a worker died under a job (the system's out-of-memory
    #: killer, a crash in native code), as opposed to an error of the job's own.
    lost_worker: tuple[type[BaseException], ...]

    def pool(self, workers: int | None) -> Any:
        """A context manager yielding a :class:`Pool`."""


class LocalExecutor:
    """A process pool on this machine (the default).

    Parameters
    ----------
    start_method : {"fork", "spawn", "forkserver"}, optional
        How workers start; default the platform's (fork on Linux: cheap, and the generator's
        Embree state is fork-safe). ``bench`` uses ``spawn``, since its parent may have loaded torch.
    """

    name = "local"
    lost_worker = (BrokenProcessPool,)

    def __init__(self, start_method: str | None = None):
        self.start_method = start_method

    @contextmanager
    def pool(self, workers: int | None) -> Iterator[ProcessPoolExecutor]:
        ctx = multiprocessing.get_context(self.start_method) if self.start_method else None
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=ctx,
                                 initializer=single_thread) as pool:
            yield pool


class _RayPool:
    def __init__(self, ray: Any, num_cpus: int):
        self._ray = ray
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_call_single_thread)

    def submit(self, fn: Callable, *args: Any) -> Future:
        return self._remote.remote(fn, *args).future()


class RayExecutor:
    """Jobs as Ray tasks, on a local Ray instance or the cluster at ``address``.

    Parameters
    ----------
    address : str, optional
        ``HOST:PORT`` of a running cluster (``ray start --head``); default: join the instance this
        process already started (``ray.init``), or start a local one.
    """

    name = "ray"

    def __init__(self, address: str | None = None):
        self.address = address

    @property
    def lost_worker(self) -> tuple[type[BaseException], ...]:
        import ray.exceptions as rx  # the pool imported Ray already

        return (rx.WorkerCrashedError, rx.NodeDiedError, rx.LocalRayletDiedError, rx.OutOfMemoryError)

    @contextmanager
    def pool(self, workers: int | None) -> Iterator[_RayPool]:
        try:
            import ray
        except ImportError:
            raise ExecutorError("the Ray executor needs Ray: pip install 'skyscan[ray]'") from None
        started = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                      "runtime_env": {"env_vars": SINGLE_THREAD_ENV}}
            if self.address:
                kwargs["address"] = self.address
            elif workers:
                kwargs["num_cpus"] = workers
            try:
                ray.init(**kwargs)
            except (ConnectionError, RuntimeError) as e:
                raise ExecutorError(f"cannot start or reach Ray at {self.address or 'local'}: {e}") from None
            started = True
        try:
            yield _RayPool(ray, workers or int(ray.cluster_resources().get("CPU", 1)))
        finally:
            if started:
                ray.shutdown()


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """:class:`ExecutorError` unless ``address`` (``HOST:PORT``, or ``ray://HOST:PORT``) takes a
    TCP connection within ``timeout_s``. Ray's own connect retries an unreachable address for
    minutes, printing warnings; this says what is wrong at once, before any output is made."""
    target = address[len("ray://"):] if address.startswith("ray://") else address
    host, sep, port = target.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ExecutorError(f"--address {address!r}: expected HOST:PORT (the head node's port, 6379 unless "
                            "'ray start --head --port' said otherwise)")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as e:
        raise ExecutorError(f"cannot reach Ray at {address}: {e} (is 'ray start --head' running there?)") from None


def make_executor(kind: str = "local", address: str | None = None,
                  start_method: str | None = None) -> Executor:
    """The executor named ``kind`` (``local`` or ``ray``); a Ray ``address`` must be reachable."""
    if kind == "local":
        if address:
            raise ExecutorError("--address is for --executor ray")
        return LocalExecutor(start_method)
    if kind == "ray":
        if address and address != "auto":
            check_reachable(address)
        return RayExecutor(address)
    raise ExecutorError(f"unknown executor {kind!r}; use local or ray")


def run_jobs(executor: Executor | None, fn: Callable, jobs: Iterable[Any], workers: int | None,
             on_done: Callable[[Any, Any], None], in_flight_per_worker: int = 2,
             name: Callable[[Any], str] = str) -> None:
    """Run ``fn(job)`` for every job; call ``on_done(job, result)`` in this process as each ends.

    At most ``in_flight_per_worker * workers`` jobs are submitted at a time, so an interrupt loses
    little. With one worker (or no executor) the jobs run here, in order. An exception from ``fn``
    propagates (jobs that must not stop the batch catch their own). A worker process that dies
    (the system's out-of-memory killer, a crash in native code) is one :class:`ExecutorError`
    naming the jobs then in flight (``name(job)``), one of which it was running.
    """
    jobs = list(jobs)
    workers = workers or os.cpu_count() or 1
    if executor is None or workers == 1 or len(jobs) <= 1:
        for job in jobs:
            on_done(job, fn(job))
        return
    with executor.pool(workers) as pool:
        queue = iter(jobs)
        pending: dict[Future, Any] = {}
        try:
            for job in queue:
                pending[pool.submit(fn, job)] = job
                if len(pending) >= in_flight_per_worker * workers:
                    break
            while pending:
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for f in finished:
                    result = f.result()  # raising, f's job is still among the pending
                    on_done(pending.pop(f), result)
                    nxt = next(queue, None)
                    if nxt is not None:
                        pending[pool.submit(fn, nxt)] = nxt
        except executor.lost_worker:  # a local pool fails every job in flight with it: name them
            running = ", ".join(name(j) for j in pending.values())
            raise ExecutorError(f"a worker process died (killed by the system, out of memory?) while "
                                f"one of these ran: {running}") from None
