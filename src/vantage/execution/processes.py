"""What every job process is given: its environment (one render and BLAS thread), an end when its parent
ends, and the thread counts torch may use."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import TYPE_CHECKING

from vantage.errors import SettingError

if TYPE_CHECKING:
    pass


def job_environment(env: Mapping[str, str] | None) -> dict[str, str]:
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


def init_worker(environment: dict[str, str]) -> None:
    exit_with_parent()
    os.environ.update(environment)


@contextmanager
def environment_set(env: Mapping[str, str]) -> Iterator[None]:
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
