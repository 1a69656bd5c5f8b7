"""The worker mechanism inside one job: per-process state built once from a factory, an ordered map over
items in this process or in spawned ones (restarted if a worker dies), one progress bar, a spool."""

from __future__ import annotations

import logging
import multiprocessing
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING, Any, TypeVar

from tqdm import tqdm

from vantage.errors import SettingError, VantageError
from vantage.execution.processes import exit_with_parent, one_thread_per_process, torch_threads

if TYPE_CHECKING:
    from vantage.spool import Spool


J = TypeVar("J")


R = TypeVar("R")


S = TypeVar("S")


logger = logging.getLogger(__name__)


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
            terminate_pool(pool)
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
            terminate_pool(pool)
            raise
        pool.shutdown()
        return


def terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Shut ``pool`` down without waiting for its queued work, and kill its workers."""
    processes = list(pool._processes.values())  # no public handle on the workers before Python 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
