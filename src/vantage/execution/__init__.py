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

One module per part: :mod:`.config` (where jobs go), :mod:`.executors` (local processes, Ray),
:mod:`.mapping` (:func:`map_ordered`), :mod:`.processes` (job environments, thread counts).
"""

from vantage.execution.config import ExecutionConfig
from vantage.execution.executors import Executor, JobOutcome, LocalExecutor, RayExecutor, make_executor
from vantage.execution.mapping import map_ordered
from vantage.execution.processes import exit_with_parent, one_thread_per_process, torch_threads

__all__ = [
    "ExecutionConfig",
    "Executor",
    "JobOutcome",
    "LocalExecutor",
    "RayExecutor",
    "exit_with_parent",
    "make_executor",
    "map_ordered",
    "one_thread_per_process",
    "torch_threads",
]
