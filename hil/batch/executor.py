"""One executor for batch work (the fault campaign, the sweep): this process, a local process pool, or a Dask
cluster (`--scheduler tcp://HOST:PORT`).

A batch is one module-level function `fn(shared, *args)` over tasks, each with
a label that names it in a report.  `shared` is what every task of the batch
needs (the loss map, the firmware build, the cycle), built once by the caller
and shipped once to each worker (the pool's initializer; Dask: scattered to
every worker), not once per task.  `run` yields (index, result) as tasks
finish.  A task that raises is reported (`on_retry`) and run once more; if it
fails again the batch stops with `TaskFailedError`, which names the task.  A Dask worker lost mid-task has its
tasks run again elsewhere by the scheduler; a lost scheduler stops the batch with `ClusterError`.  An
interruption (Ctrl-C, SIGTERM as `hil.bench.signals.Terminated`) cancels what has
not run: the pool's processes are stopped, the cluster's tasks cancelled.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from hil.bench.signals import STOP_SIGNALS, deferred, interrupted

Fn = Callable[..., Any]


@dataclass(frozen=True)
class Task:
    label: str  # what a report calls it ("bit_flip seed 3")
    args: tuple


class TaskFailedError(RuntimeError):
    """A task failed twice; the message names it and its error."""


class ClusterError(RuntimeError):
    """The Dask scheduler cannot be reached or used; the message says which and why."""


def _why(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


class Executor:
    """Runs a batch in this process (`workers` 1), or in a pool of `workers` processes."""

    def __init__(self, workers: int = 1) -> None:
        if workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        self.workers = workers

    def close(self) -> None:
        """Nothing held between batches (each batch's pool ends with it)."""

    def run(
        self, fn: Fn, shared: Any, tasks: Sequence[Task], on_retry: Callable[[Task, str], None] | None = None
    ) -> Iterator[tuple[int, Any]]:
        if self.workers == 1 or len(tasks) <= 1:
            yield from self._here(fn, shared, tasks, on_retry)
        else:
            yield from self._pool(fn, shared, tasks, on_retry)

    @staticmethod
    def _here(fn: Fn, shared: Any, tasks: Sequence[Task], on_retry) -> Iterator[tuple[int, Any]]:
        for i, task in enumerate(tasks):
            try:
                result = fn(shared, *task.args)
            except Exception as exc:
                if interrupted(exc):
                    raise
                _report(on_retry, task, exc)
                try:
                    result = fn(shared, *task.args)
                except Exception as again:
                    if interrupted(again):
                        raise
                    raise TaskFailedError(f"{task.label} failed twice: {_why(again)}") from None
            yield i, result

    def _pool(self, fn: Fn, shared: Any, tasks: Sequence[Task], on_retry) -> Iterator[tuple[int, Any]]:
        pool = ProcessPoolExecutor(
            min(self.workers, len(tasks)), multiprocessing.get_context("spawn"), _init_worker, (fn, shared)
        )  # no idle worker
        running: dict[Future, tuple[int, bool]] = {}
        try:
            with deferred():
                for i, task in enumerate(tasks):
                    running[pool.submit(_call, *task.args)] = (i, False)
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    i, retried = running.pop(future)
                    exc = future.exception()
                    if exc is None:
                        yield i, future.result()
                    elif retried:
                        raise TaskFailedError(f"{tasks[i].label} failed twice: {_why(exc)}")
                    else:
                        _report(on_retry, tasks[i], exc)
                        with deferred():
                            running[pool.submit(_call, *tasks[i].args)] = (i, True)
        except BaseException:
            for future in running:
                future.cancel()
            for process in list(getattr(pool, "_processes", {}).values()):  # stop what is running now
                process.kill()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _report(on_retry, task: Task, exc: BaseException) -> None:
    if on_retry is not None:
        on_retry(task, _why(exc))


PR_SET_PDEATHSIG = 1  # linux/prctl.h
MAX_CANCELS = 3  # a task the Dask cluster cancels (its shared data lost with a worker) is submitted again this often
_WORKER: tuple[Fn, Any] | None = None  # a pool worker's batch function and shared data


def _init_worker(fn: Fn, shared: Any) -> None:
    """A pool process: Ctrl-C is the parent's to handle; SIGTERM (the parent's `terminate`) ends it; on Linux
    it also ends when the parent does, however the parent ends."""
    global _WORKER
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    if sys.platform == "linux":
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    _WORKER = (fn, shared)


def _call(*args: Any) -> Any:
    fn, shared = _WORKER  # type: ignore[misc]
    return fn(shared, *args)


def _drop_every_record() -> logging.Filter:
    silenced = logging.Filter()
    silenced.filter = lambda record: False  # type: ignore[method-assign]
    return silenced


class DaskExecutor:
    """Runs a batch on a Dask cluster; its workers import this project (the same installation)."""

    def __init__(self, scheduler: str, connect_timeout_s: float = 10.0) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ClusterError("--scheduler needs dask.distributed: pip install 'shuttle-hil[cluster]'") from None
        try:
            self.client = Client(scheduler, timeout=connect_timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ClusterError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        self.scheduler = scheduler
        # a lost scheduler: the client logs its reconnection attempts, then cancels every future; `run` says so
        # (silenced while this executor is open: a filter of its own, so that executors open at once each take
        # theirs away at `close` and the process's level is never touched)
        self._client_log = logging.getLogger("distributed.client")
        self._silenced = _drop_every_record()
        self._client_log.addFilter(self._silenced)

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            self._client_log.removeFilter(self._silenced)

    def run(
        self, fn: Fn, shared: Any, tasks: Sequence[Task], on_retry: Callable[[Task, str], None] | None = None
    ) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        client = self.client
        shared_ref = client.scatter([shared], broadcast=True, hash=False)  # once to every worker
        index: dict[str, tuple[int, bool]] = {}
        cancels = [0] * len(tasks)

        def submit(i: int, retried: bool):
            future = client.submit(fn, shared_ref[0], *tasks[i].args, pure=False)
            index[future.key] = (i, retried)
            return future

        futures = [submit(i, False) for i in range(len(tasks))]
        pending = as_completed(futures, loop=client.loop)
        try:
            for future in pending:
                i, retried = index.pop(future.key)
                if future.status == "cancelled" and client.status != "running":  # the client lost its scheduler
                    raise ClusterError(f"lost the Dask scheduler {self.scheduler} in the middle of the batch "
                                       f"({tasks[i].label} was not finished)")  # fmt: skip
                if future.status == "cancelled":  # by the cluster: a worker lost with the shared data it held
                    cancels[i] += 1
                    if cancels[i] > MAX_CANCELS:
                        raise ClusterError(f"the Dask cluster cancelled {tasks[i].label} {cancels[i]} times")
                    if shared_ref[0].status != "finished":  # scattered again, to the workers there are now
                        shared_ref[:] = client.scatter([shared], broadcast=True, hash=False)
                    futures.remove(future)
                    again = submit(i, retried)
                    futures.append(again)
                    pending.add(again)
                    continue
                if future.status == "finished":
                    yield i, future.result()
                    futures.remove(future)
                    continue
                exc = future.exception()
                if retried:
                    raise TaskFailedError(f"{tasks[i].label} failed twice: {_why(exc)}")
                _report(on_retry, tasks[i], exc)
                futures.remove(future)
                again = submit(i, True)
                futures.append(again)
                pending.add(again)
        except BaseException:
            client.cancel(futures)
            raise
        finally:
            client.cancel(shared_ref)


def open_executor(scheduler: str | None, workers: int) -> Executor | DaskExecutor:
    """The Dask cluster at `scheduler`, else a local pool of `workers` processes (1: this process)."""
    return DaskExecutor(scheduler) if scheduler else Executor(workers)
