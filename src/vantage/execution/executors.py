"""Independent jobs on local processes or a Ray cluster: ``executor.run(fn, jobs)`` yields a
:class:`JobOutcome` per job as it finishes; a job that raises is an outcome with ``error`` set."""

from __future__ import annotations

import logging
import math
import multiprocessing
import traceback
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Self

from vantage.errors import VantageError
from vantage.execution.config import ExecutionConfig
from vantage.execution.mapping import J, R, terminate_pool
from vantage.execution.processes import environment_set, init_worker, job_environment

if TYPE_CHECKING:
    from ray import ObjectRef


@dataclass(frozen=True)
class JobOutcome(Generic[R]):
    """What became of ``jobs[index]``: its ``value``, or a one-line ``error`` with the traceback in ``detail``."""

    index: int
    value: R | None
    error: str | None
    detail: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _one_line(exc: BaseException) -> str:
    """``"ExceptionType: first line of the message"``."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def _failure(index: int, exc: BaseException) -> JobOutcome[Any]:
    return JobOutcome(index, None, _one_line(exc), "".join(traceback.format_exception(exc)))


def _call(fn: Callable[[J], R], job: J) -> tuple[R | None, str | None, str | None]:
    """Run one job where it lands; an exception comes back as ``(None, one line, traceback)``."""
    try:
        return fn(job), None, None
    except Exception as exc:
        return None, _one_line(exc), "".join(traceback.format_exception(exc))


class Executor(ABC):
    """Runs ``fn(job)`` for a sequence of jobs; use as a context manager or call :meth:`close`."""

    name: str

    @abstractmethod
    def run(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[JobOutcome[R]]:
        """Run fn(job) for every job; yield outcomes as each job finishes (any order).

        ``fn`` must be module-level (picklable by reference). Jobs are submitted when iteration starts;
        leaving the loop early cancels the jobs that have not finished.
        """

    @abstractmethod
    def close(self) -> None:
        """Cancel what is pending and release the workers."""

    def abort(self) -> None:
        """Stop now: drop queued jobs and stop running ones (their artifacts are written atomically, so
        nothing half-done survives). The default is :meth:`close`."""
        self.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc_info: object) -> None:
        # Ctrl-C (or a kill turned into an exception) means "stop", not "finish the running jobs first"
        if exc_type is not None and not issubclass(exc_type, Exception):
            self.abort()
        else:
            self.close()


class LocalExecutor(Executor):
    """Jobs on this machine: in-process and serially for ``workers=1``, else in ``workers`` spawned processes.

    Worker processes are started with "spawn" (no GL context or torch state crosses a fork), are not
    daemonic (a job may start its own process pool, as evaluation does), are created on the first
    :meth:`run` and reused until :meth:`close`. The environment is set when a worker starts, after it
    has re-imported the caller's ``__main__`` module (keep heavy imports out of a script's top level).
    A worker that dies (a segfault) fails every unfinished job of that run with ``BrokenProcessPool``;
    the next run starts fresh workers. With ``workers=1`` jobs run serially in the caller's process:
    only ``env`` is applied, around each job, and the thread defaults are not.
    """

    name = "local"

    def __init__(self, workers: int = 1, env: Mapping[str, str] | None = None) -> None:
        if workers < 1:
            raise VantageError(f"workers={workers}: give at least 1")
        self.workers = workers
        self.env = dict(env or {})
        self._pool: ProcessPoolExecutor | None = None

    def run(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[JobOutcome[R]]:
        if self.workers == 1:
            for index, job in enumerate(jobs):
                with environment_set(self.env):
                    yield JobOutcome(index, *_call(fn, job))
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=init_worker,
                initargs=(job_environment(self.env),),
            )
        futures = {self._pool.submit(_call, fn, job): index for index, job in enumerate(jobs)}
        try:
            for future in as_completed(futures):
                yield self._outcome(futures[future], future)
        except GeneratorExit:  # the caller left the loop: drop the queued jobs, let running ones finish
            for future in futures:
                future.cancel()
            raise
        except BaseException:  # Ctrl-C while waiting: stop now rather than wait for running jobs
            self._terminate()
            raise

    def _outcome(self, index: int, future: Future[tuple[Any, str | None, str | None]]) -> JobOutcome[Any]:
        exc = future.exception()
        if exc is None:
            return JobOutcome(index, *future.result())
        if isinstance(exc, BrokenProcessPool) and self._pool is not None:
            self._pool.shutdown(wait=False)
            self._pool = None
        return _failure(index, exc)

    def _terminate(self) -> None:
        """Shut the pool down without waiting and kill its workers."""
        pool, self._pool = self._pool, None
        if pool is not None:
            terminate_pool(pool)

    def close(self) -> None:
        """Cancel queued jobs, wait for running ones, and stop the worker processes."""
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(cancel_futures=True)

    def abort(self) -> None:
        self._terminate()


class RayExecutor(Executor):
    """Jobs as Ray tasks, at most ``workers`` in flight, each reserving ``cpus_per_job``/``gpus_per_job``.

    ``address=None`` starts a local Ray instance sized for ``workers`` jobs (or ``num_cpus``) and stops it
    on :meth:`close`; ``"auto"`` or ``"ray://host:port"`` joins a running cluster. If Ray is already
    initialized in this process, that instance is used and left running. Tasks are not retried: a job
    whose worker dies is an error outcome, as with local processes. ``fn``'s module must be importable on
    the workers: Ray adds the driver's script directory and working directory to their path; for other
    code, set ``PYTHONPATH`` in ``env``. Job output goes to Ray's logs, not to this terminal.
    """

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        workers: int = 2,
        cpus_per_job: float = 1.0,
        gpus_per_job: float = 0.0,
        env: Mapping[str, str] | None = None,
        num_cpus: int | None = None,
    ) -> None:
        import ray

        if workers < 1:
            raise VantageError(f"workers={workers}: give at least 1")
        self.workers = workers
        self._ray = ray
        self._pending: set[ObjectRef[Any]] = set()  # submitted by any run() and not yet collected
        self._started = not ray.is_initialized()
        if self._started:
            self._init(address, num_cpus or math.ceil(workers * cpus_per_job))
            self._check_resources(cpus_per_job, gpus_per_job)
        self._task = ray.remote(_call).options(
            num_cpus=cpus_per_job,
            num_gpus=gpus_per_job,
            max_retries=0,
            runtime_env={"env_vars": job_environment(env)},
        )

    def _init(self, address: str | None, num_cpus: int) -> None:
        try:
            if address is None:
                self._ray.init(
                    num_cpus=num_cpus,
                    include_dashboard=False,
                    object_store_memory=256 * 2**20,  # jobs pass paths and small results, not arrays
                    log_to_driver=False,
                    logging_level=logging.WARNING,
                )
            else:
                self._ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        except Exception as exc:
            where = f"join the Ray cluster at {address!r}" if address else "start a local Ray instance"
            fix = "start it with `ray start --head` or leave ray_address unset" if address else "use executor 'local'"
            raise VantageError(f"cannot {where} ({_one_line(exc)}): {fix}") from exc

    def _check_resources(self, cpus_per_job: float, gpus_per_job: float) -> None:
        """Fail now, not hang, when one job needs more than the instance we started has."""
        total = self._ray.cluster_resources()
        for resource, need in (("CPU", cpus_per_job), ("GPU", gpus_per_job)):
            if need > total.get(resource, 0):
                have = total.get(resource, 0)
                self.close()
                raise VantageError(
                    f"{resource.lower()}s_per_job={need:g} but the local Ray instance has {have:g} {resource}s: "
                    f"lower it or join a cluster that has them with ray_address"
                )

    def run(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[JobOutcome[R]]:
        fn_ref = self._ray.put(fn)
        in_flight: dict[ObjectRef[Any], int] = {}
        try:
            for index, job in enumerate(jobs):
                if len(in_flight) == self.workers:
                    yield self._next_outcome(in_flight)
                ref = self._task.remote(fn_ref, job)
                in_flight[ref] = index
                self._pending.add(ref)
            while in_flight:
                yield self._next_outcome(in_flight)
        finally:  # left early or interrupted: cancel what is still running
            if in_flight and self._ray.is_initialized():
                self._cancel(in_flight)

    def _next_outcome(self, in_flight: dict[ObjectRef[Any], int]) -> JobOutcome[Any]:
        [ref], _ = self._ray.wait(list(in_flight), num_returns=1)
        index = in_flight.pop(ref)
        self._pending.discard(ref)
        try:
            return JobOutcome(index, *self._ray.get(ref))
        except Exception as exc:
            return _failure(index, self._cause(exc))

    def _cause(self, exc: BaseException) -> BaseException:
        """The exception behind Ray's wrappers (e.g. the error that stopped a job's arguments from unpickling)."""
        from ray.exceptions import RaySystemError, RayTaskError

        while True:
            if isinstance(exc, RayTaskError) and isinstance(exc.cause, BaseException):
                exc = exc.cause
            elif isinstance(exc, RaySystemError) and isinstance(exc.client_exc, BaseException):
                exc = exc.client_exc
            else:
                return exc

    def _cancel(self, refs: Iterable[ObjectRef[Any]]) -> None:
        for ref in list(refs):
            self._ray.cancel(ref, force=True)
            self._pending.discard(ref)

    def close(self) -> None:
        """Cancel jobs still in flight; stop Ray if this executor started it."""
        if self._ray.is_initialized():
            self._cancel(self._pending)
            if self._started:
                self._ray.shutdown()
        self._started = False


def make_executor(config: ExecutionConfig) -> Executor:
    """The executor ``config`` describes."""
    if config.executor == "ray":
        return RayExecutor(config.ray_address, config.workers, config.cpus_per_job, config.gpus_per_job, config.env)
    return LocalExecutor(config.workers, config.env)
