"""Where the study's chunks run: one ``concurrent.futures.Executor`` for every mode.

``open_executor`` gives an executor and a handle to a value every call shares (the task scenes):

- one worker: ``InProcess``, each call run in this process when it is submitted;
- more workers: a ``ProcessPoolExecutor`` whose initialiser hands each worker process the shared
  value once (the handle is a ``Shared`` name) and limits BLAS to one thread; the workers end
  with the command (``lifetime.pool_worker``: a parent's death, Ctrl-C and SIGTERM included);
- a Dask scheduler: ``Client.get_executor()``, the shared value scattered to every worker (the
  handle is its future, which Dask resolves).

``run_jobs`` submits jobs through any of them and yields the results as they complete.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from typing import Any, TypeVar

from threadpoolctl import threadpool_limits

from tpi_logs.errors import InvalidArgumentError, TpiError
from tpi_logs.lifetime import pool_worker

R = TypeVar("R")


class InProcess(Executor):
    """An executor that runs each call in this process, at ``submit``."""

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> Future[R]:
        future: Future[R] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future


_WORKER_VALUES: dict[str, Any] = {}
"""The values a process-pool worker was handed by its initialiser (one process's own copy)."""


@dataclass(frozen=True)
class Shared:
    """A value each pool worker holds once, passed to calls by ``name`` instead of by pickle."""

    name: str


def shared_value(value: Any) -> Any:
    """The value behind a ``Shared`` handle (in a pool worker); any other value as it is."""
    return _WORKER_VALUES[value.name] if isinstance(value, Shared) else value


def _init_worker(name: str, value: Any, setup: Callable[[], None] | None = None) -> None:
    """Process pool initialiser: the shared value, sent once per worker, and one BLAS thread.

    The pool already puts one worker on each core; BLAS threads on top of that only contend
    (an 80x80 ``eigh`` of the smoother took 30-64 ms threaded against 0.35 ms on one thread).
    """
    threadpool_limits(1, user_api="blas")
    _WORKER_VALUES[name] = value
    if setup is not None:
        setup()


@contextmanager
def open_executor(
    shared: Any,
    *,
    workers: int,
    scheduler: str | None = None,
    setup: Callable[[], None] | None = None,
) -> Iterator[tuple[Executor, Any, int]]:
    """(executor, handle of ``shared``, calls to keep in flight) for the mode; shut down on exit.
    ``setup`` is called once in each pool worker as it starts (a process pool only).

    ``scheduler`` is a Dask scheduler address or ``"local"`` (a ``LocalCluster`` of one worker
    per core); without it ``workers`` > 1 is a process pool, 1 runs in this process.
    """
    if scheduler:
        with _dask_executor(shared, scheduler) as opened:
            yield opened
    elif workers > 1:
        pool = ProcessPoolExecutor(
            workers, initializer=pool_worker, initargs=(_init_worker, "tasks", shared, setup)
        )
        try:
            yield pool, Shared("tasks"), workers * 64
        except BaseException:  # an error, Ctrl-C or SIGTERM: stop the workers now, not after
            _terminate(pool)  # their current chunk
            raise
        finally:
            pool.shutdown(cancel_futures=True)
    else:
        yield InProcess(), shared, 1


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's worker processes (``ProcessPoolExecutor`` has no public way)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        with suppress(Exception):
            process.terminate()


@contextmanager
def _dask_executor(shared: Any, scheduler: str) -> Iterator[tuple[Executor, Any, int]]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise TpiError("a scheduler needs dask.distributed: pip install 'tpi-logs[dask]'") from None
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=os.cpu_count() or 1, threads_per_worker=1, dashboard_address=None
        )
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=10)
        except OSError as exc:
            raise InvalidArgumentError(f"scheduler {scheduler!r}: cannot connect ({exc})") from None
    try:
        executor = client.get_executor(pure=False)
        handle = client.scatter(shared, broadcast=True)
        yield executor, handle, max(1, sum(client.nthreads().values())) * 64
        executor.shutdown(wait=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_jobs(
    executor: Executor,
    fn: Callable[..., R],
    jobs: Sequence[Any],
    *args: Any,
    in_flight: int = 1,
) -> Iterator[R]:
    """``fn(index, job, *args)`` for every job, yielded as each completes (any order).

    At most ``in_flight`` calls are submitted ahead, so results are consumed while the rest run.
    """
    queue = iter(enumerate(jobs))
    pending: set[Future[R]] = set()

    def top_up() -> None:
        for index, job in queue:
            pending.add(executor.submit(fn, index, job, *args))
            if len(pending) >= in_flight:
                return

    top_up()
    while pending:
        done, rest = wait(pending, return_when=FIRST_COMPLETED)
        pending.clear()
        pending.update(rest)
        for future in done:
            yield future.result()
        top_up()
