"""Run independent jobs (renders, fine-tunes, evaluations) on local processes or a Ray cluster.

``make_executor(config)`` gives an :class:`Executor`; ``executor.run(fn, jobs)`` calls ``fn(job)`` for
every job and yields a :class:`JobOutcome` per job as it finishes. A job that raises becomes an outcome
with ``error`` set; the other jobs go on. ``fn`` must be a module-level function (it is pickled by
reference, so worker processes import its module) and jobs and results must pickle.

Every job process gets ``MUJOCO_GL=egl`` (unless set), ``LP_NUM_THREADS=1`` and ``OMP_NUM_THREADS=1``
(N jobs on N cores, not N x N render threads), then the executor's ``env``. A local worker process
ends itself when the process that started it is gone (:func:`exit_with_parent`), so a killed run leaves
no orphan computing beside its rerun.

Inside one job, :func:`map_ordered` is the worker mechanism of demonstration collection, re-rendering
and evaluation: per-process state built once from a factory (a simulator, a renderer, a policy), an
ordered map over items in this process or in spawned ones, one progress bar, one place that sets
thread counts (:func:`torch_threads`, :func:`one_thread_per_process`).
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import os
import sys
import threading
import time
import traceback
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Literal, Self, TypeVar

from pydantic import BaseModel, ConfigDict, Field
from tqdm import tqdm

from vantage.errors import SettingError, VantageError

if TYPE_CHECKING:
    from ray import ObjectRef

    from vantage.spool import Spool

J = TypeVar("J")
R = TypeVar("R")
S = TypeVar("S")

logger = logging.getLogger(__name__)


class ExecutionConfig(BaseModel):
    """Where jobs run: ``local`` processes or a ``ray`` cluster, and how many at once."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    executor: Literal["local", "ray"] = "local"
    workers: int = Field(2, ge=1, description="local: processes; ray: most jobs in flight")
    ray_address: str | None = Field(
        None, description='None: start a local Ray instance; "auto" or "ray://host:port": join a cluster'
    )
    cpus_per_job: float = Field(1.0, gt=0, description="Ray CPUs reserved per job")
    gpus_per_job: float = Field(0.0, ge=0, description="Ray GPUs reserved per job")
    env: dict[str, str] = Field(default_factory=dict, description="extra environment variables for every job process")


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


def _job_environment(env: Mapping[str, str] | None) -> dict[str, str]:
    """The variables every job process gets: headless MuJoCo, one render and one OpenMP thread, then ``env``."""
    environment = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "LP_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    environment.update(env or {})
    return environment


def exit_with_parent(poll_seconds: float = 1.0) -> None:
    """End this worker process once the process that started it is gone.

    A parent killed by SIGKILL (or a SIGTERM, which runs no clean-up) cannot stop its workers, and an
    orphaned worker would go on with a fine-tune or evaluation that nobody waits for, beside the rerun
    that does the same work. Stopping mid-job loses nothing finished: artifacts are written to a
    temporary path and renamed. A daemon thread checks ``os.getppid()`` every ``poll_seconds``.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_seconds)
        os._exit(1)

    threading.Thread(target=watch, name="vantage-exit-with-parent", daemon=True).start()


def _init_worker(environment: dict[str, str]) -> None:
    exit_with_parent()
    os.environ.update(environment)


@contextmanager
def _environ(env: Mapping[str, str]) -> Iterator[None]:
    """Set ``env`` in ``os.environ`` for the block, then put back what was there."""
    saved = {key: os.environ.get(key) for key in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


@contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run a block with ``n`` torch CPU threads (None: leave them) and restore the previous count after it.

    One is the default everywhere: on a shared 2-core machine two threads were measured up to 25×
    slower than one for training and 7× for a BO step (both cores contend with rendering and other
    processes).
    """
    if n is None:
        yield
        return
    if n < 1:
        raise SettingError("threads", n, "give at least 1")
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def one_thread_per_process() -> None:
    """The limits of a worker process that shares the cores with others: one llvmpipe render thread and
    one OpenMP thread (unless set; read when the first GL context and thread pool start), one torch thread."""
    os.environ.setdefault("LP_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)


_process_state: dict[str, Any] = {}  # map_ordered's per-process state, in its spawned workers


def _start_process(factory: Callable[[], Any]) -> None:
    exit_with_parent()
    one_thread_per_process()
    _process_state["state"] = factory()


def _apply_in_process(work: Callable[[Any, J], R], indexed: tuple[int, J]) -> tuple[int, R]:
    index, item = indexed
    return index, work(_process_state["state"], item)


def map_ordered(
    work: Callable[[S, J], R],
    items: Sequence[J],
    state: Callable[[], S],
    *,
    workers: int = 1,
    desc: str = "",
    unit: str = "item",
    progress: bool = True,
    weight: Callable[[J], int] | None = None,
    postfix: Callable[[list[R]], dict[str, Any]] | None = None,
    spool: Spool | None = None,
) -> list[R]:
    """``[work(state, item) for item in items]``, with ``state = state()`` built once per process.

    ``workers == 1`` (or a single item) runs in this process, with one torch thread for the map and the
    previous count restored after it; otherwise in ``workers`` spawned processes (no GL context or
    torch state crosses a fork), each limited to one thread (:func:`one_thread_per_process`), items
    handed out one at a time as workers free up. Results come back in the order of ``items`` whatever
    the order they finish in. ``work`` and ``state`` must pickle (module-level functions, classes or
    ``functools.partial`` of them). The bar counts ``weight(item)`` per item (default 1) and shows
    ``postfix(results so far)``. An exception in ``work`` stops the map and reaches the caller; the
    state's ``close()``, if it has one, is called in this process (worker processes end with the pool).
    A worker process that dies is replaced and its unfinished items run again (:func:`_map_in_processes`).
    With a ``spool`` (:mod:`vantage.spool`), each result is kept there as it comes and the results found
    there are taken instead of computed: a map stopped by a kill, started again, does only the rest.
    """
    if workers < 1:
        raise SettingError("workers", workers, "give at least 1")
    done: dict[int, R] = {}
    kept = spool.load(len(items)) if spool is not None else {}
    if kept and progress:
        print(f"{desc or 'map'}: going on with {len(kept)} of {len(items)} {unit}s kept by a run that stopped",
              file=sys.stderr)  # fmt: skip
    total = sum(weight(item) for item in items) if weight else len(items)
    bar = tqdm(total=total, desc=desc, unit=unit, disable=not progress)

    def count(results: Mapping[int, R]) -> None:
        bar.update(sum(weight(items[i]) for i in results) if weight else len(results))
        if postfix is not None:
            bar.set_postfix(postfix(list(done.values())))

    def record(index: int, result: R) -> None:
        if spool is not None:
            spool.put(index, result)
        done[index] = result
        count({index: result})

    if kept:
        done.update(kept)
        count(kept)

    try:
        if len(done) == len(items):
            pass  # nothing left to compute (no items, or all kept in the spool): no state to build
        elif workers == 1 or len(items) - len(done) == 1:
            with torch_threads(1):
                local = state()
                try:
                    for index, item in enumerate(items):
                        if index not in done:
                            record(index, work(local, item))
                finally:
                    if callable(getattr(local, "close", None)):
                        local.close()
        else:
            _map_in_processes(work, items, state, workers, record, done, desc or "a map")
    finally:
        bar.close()
    return [done[i] for i in range(len(items))]


def _map_in_processes(
    work: Callable[[S, J], R],
    items: Sequence[J],
    state: Callable[[], S],
    workers: int,
    record: Callable[[int, R], None],
    done: Mapping[int, R],
    what: str,
) -> None:
    """``map_ordered``'s spawned workers: ``record(index, result)`` for each item as it finishes.

    A worker that dies (a native crash, the kernel's out-of-memory killer) takes its item with it;
    a ``multiprocessing.Pool`` would then wait for that item forever. Here the workers are started
    again and the unfinished items handed out anew (a result depends on its item alone, so a retry
    gives what the lost try would have), as long as the workers keep finishing items: two deaths in a
    row with nothing finished between them are a one-line error. An exception in ``work``, or
    Ctrl-C, stops the workers at once instead of letting the queued items run.
    """
    context = multiprocessing.get_context("spawn")
    fruitless = 0  # starts in a row that finished nothing
    while True:
        pending = [i for i in range(len(items)) if i not in done]
        pool = ProcessPoolExecutor(
            min(workers, len(pending)), mp_context=context, initializer=_start_process, initargs=(state,)
        )
        try:
            futures = [pool.submit(_apply_in_process, work, (i, items[i])) for i in pending]
            for future in as_completed(futures):
                record(*future.result())
        except BrokenProcessPool as exc:
            _terminate(pool)
            fruitless = fruitless + 1 if len(done) == len(items) - len(pending) else 0
            if fruitless == 2:
                raise VantageError(
                    f"{what}: worker processes died twice in a row without finishing an item (a native "
                    "crash or the out-of-memory killer): rerun with fewer workers, or look for the crash"
                ) from exc
            logger.warning("%s: a worker process died; starting the workers again for %d unfinished items",
                           what, len(items) - len(done))  # fmt: skip
            continue
        except BaseException:
            _terminate(pool)
            raise
        pool.shutdown()
        return


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Shut ``pool`` down without waiting for its queued work, and kill its workers."""
    processes = list(pool._processes.values())  # no public handle on the workers before Python 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()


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
                with _environ(self.env):
                    yield JobOutcome(index, *_call(fn, job))
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(_job_environment(self.env),),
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
            _terminate(pool)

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
            runtime_env={"env_vars": _job_environment(env)},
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
