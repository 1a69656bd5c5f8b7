"""The job-execution layer: local processes and a local Ray instance give the same outcomes.

Job functions are module-level so workers import them by reference: spawned processes get this
process's ``sys.path`` (which has tests/ in it); the Ray fixture puts tests/ on its workers' path.
"""

import json
import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pydantic import ValidationError

from vantage.errors import VantageError
from vantage.execution import (
    ExecutionConfig,
    JobOutcome,
    LocalExecutor,
    RayExecutor,
    make_executor,
    map_ordered,
    torch_threads,
)

TESTS_DIR = Path(__file__).resolve().parent
JOBS = [3, 1, 4, 1, 5, 9, 2, 6]


def square(x: int) -> int:
    return x * x


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed\nsecond line of the message")
    return x


def getenv(name: str) -> str | None:
    return os.environ.get(name)


def getpid(_: object) -> int:
    return os.getpid()


def run_own_pool(n: int) -> tuple[bool, list[int]]:
    """What an evaluation job does: start rollout workers of its own."""
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        return multiprocessing.current_process().daemon, pool.map(abs, range(-n, 0))


def count_running(job: tuple[str, int]) -> int:
    """Mark this job running, count the jobs running now, hold on a moment, then unmark."""
    running, index = Path(job[0]), job[1]
    mark = running / str(index)
    mark.touch()
    try:
        time.sleep(0.3)
        return len(list(running.iterdir()))
    finally:
        mark.unlink()


def exit_worker(code: int) -> None:
    os._exit(code)


def write_pid(path: str) -> None:
    """The worker's pid, written whole (a reader polling for the file never sees it empty)."""
    Path(path + ".tmp").write_text(str(os.getpid()))
    os.replace(path + ".tmp", path)


def write_pid_and_sleep(path: str) -> None:
    if not path:
        return
    write_pid(path)
    time.sleep(60)


def write_pid_in_state_and_sleep(_state: object, path: str) -> None:
    write_pid_and_sleep(path)


def write_pid_sleep_then_mark_done(path: str) -> None:
    if not path:
        return
    write_pid(path)
    time.sleep(20)
    Path(path + ".done").write_text("finished")


class UnpicklableJob:
    """Pickles fine here; unpickling it on a worker raises ValueError."""

    def __reduce__(self) -> tuple[type, tuple[str]]:
        return int, ("not a number",)


def by_index(outcomes: list[JobOutcome]) -> dict[int, JobOutcome]:
    indices = [o.index for o in outcomes]
    assert len(set(indices)) == len(indices), "each job yields exactly one outcome"
    return {o.index: o for o in outcomes}


def values(outcomes: list[JobOutcome]) -> dict[int, object]:
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    return {i: o.value for i, o in by_index(outcomes).items()}


def wait_for(condition, what: str, seconds: float = 30) -> None:
    for _ in range(int(seconds * 10)):
        if condition():
            return
        time.sleep(0.1)
    raise AssertionError(f"gave up waiting for {what}")


def process_gone(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1].startswith("Z")  # a zombie is dead
    except (FileNotFoundError, IndexError):
        return True


# Local


def test_local_serial_and_parallel_give_each_job_its_result() -> None:
    expected = {i: x * x for i, x in enumerate(JOBS)}
    with LocalExecutor(workers=1) as serial, LocalExecutor(workers=2) as parallel:
        assert values(list(serial.run(square, JOBS))) == expected
        assert values(list(parallel.run(square, JOBS))) == expected


@pytest.mark.parametrize("workers", [1, 2])
def test_local_failing_job_is_a_one_line_error_and_the_others_succeed(workers: int) -> None:
    with LocalExecutor(workers) as executor:
        outcomes = by_index(list(executor.run(fail_on_three, [1, 2, 3, 4])))
    failed = outcomes.pop(2)
    assert not failed.ok and failed.value is None
    assert failed.error == "ValueError: three is not allowed"
    assert "Traceback" in failed.detail and "second line of the message" in failed.detail
    assert {i: o.value for i, o in outcomes.items()} == {0: 1, 1: 2, 3: 4}


def test_local_worker_is_not_daemonic_and_runs_its_own_spawn_pool() -> None:
    with LocalExecutor(workers=2) as executor:
        [outcome] = executor.run(run_own_pool, [3])
    assert outcome.error is None, outcome.detail
    assert outcome.value == (False, [3, 2, 1])


def test_local_workers_get_the_thread_defaults_and_env() -> None:
    names = ["LP_NUM_THREADS", "OMP_NUM_THREADS", "VANTAGE_TEST_VAR", "MUJOCO_GL"]
    with LocalExecutor(workers=2, env={"VANTAGE_TEST_VAR": "hello"}) as executor:
        got = values(list(executor.run(getenv, names)))
    assert got == {0: "1", 1: "1", 2: "hello", 3: os.environ.get("MUJOCO_GL", "egl")}


def test_local_in_process_applies_env_around_each_job_only() -> None:
    assert "VANTAGE_TEST_VAR" not in os.environ
    with LocalExecutor(workers=1, env={"VANTAGE_TEST_VAR": "hello"}) as executor:
        [outcome] = executor.run(getenv, ["VANTAGE_TEST_VAR"])
    assert outcome.value == "hello"
    assert "VANTAGE_TEST_VAR" not in os.environ


def test_local_pool_is_reused_across_runs() -> None:
    with LocalExecutor(workers=2) as executor:
        first = set(values(list(executor.run(getpid, range(4)))).values())
        second = set(values(list(executor.run(getpid, range(4)))).values())
    assert os.getpid() not in first
    assert len(first | second) <= 2


def test_local_crashed_worker_fails_its_job_and_the_next_run_gets_fresh_workers() -> None:
    with LocalExecutor(workers=2) as executor:
        [crashed] = executor.run(exit_worker, [3])
        assert crashed.error.startswith("BrokenProcessPool: ")
        assert values(list(executor.run(square, [2, 3]))) == {0: 4, 1: 9}


def test_local_interrupt_kills_running_jobs(tmp_path: Path) -> None:
    pid_file = tmp_path / "pid"
    executor = LocalExecutor(workers=2)
    outcomes = executor.run(write_pid_and_sleep, ["", str(pid_file)])
    assert next(outcomes).index == 0
    wait_for(pid_file.exists, "the long job to start")
    with pytest.raises(KeyboardInterrupt):
        outcomes.throw(KeyboardInterrupt)  # as if Ctrl-C arrived while run() waits
    pid = int(pid_file.read_text())
    wait_for(lambda: process_gone(pid), f"worker {pid} to be killed")
    executor.close()


def test_local_interrupt_in_the_callers_loop_stops_running_jobs_on_exit(tmp_path: Path) -> None:
    """Ctrl-C while the caller handles an outcome unwinds through ``with``: the executor must not wait
    for the jobs still running (a fine-tune can take minutes)."""
    pid_file = tmp_path / "pid"
    with pytest.raises(KeyboardInterrupt), LocalExecutor(workers=2) as executor:
        for outcome in executor.run(write_pid_sleep_then_mark_done, ["", str(pid_file)]):
            assert outcome.index == 0
            wait_for(pid_file.exists, "the long job to start")
            raise KeyboardInterrupt
    assert not Path(f"{pid_file}.done").exists(), "the executor waited for the running job to finish"
    pid = int(pid_file.read_text())
    wait_for(lambda: process_gone(pid), f"worker {pid} to be killed")


ORPHAN_PARENTS = {
    "executor": "list(LocalExecutor(workers=2).run(write_pid_and_sleep, pids))",
    "map_ordered": "map_ordered(write_pid_in_state_and_sleep, pids, dict, workers=2, progress=False)",
}


@pytest.mark.parametrize("parent", sorted(ORPHAN_PARENTS))
def test_workers_end_when_their_parent_is_killed(parent: str, tmp_path: Path) -> None:
    """A run killed with SIGKILL runs no clean-up: its workers must not go on with jobs nobody waits for."""
    pid_files = [str(tmp_path / f"pid{i}") for i in range(2)]
    script = (
        f"import sys; sys.path.insert(0, {str(TESTS_DIR)!r})\n"
        "from vantage.execution import LocalExecutor, map_ordered\n"
        "from test_execution import write_pid_and_sleep, write_pid_in_state_and_sleep\n"
        f"pids = {pid_files!r}\n{ORPHAN_PARENTS[parent]}\n"
    )
    runner = subprocess.Popen([sys.executable, "-c", script])
    try:
        wait_for(lambda: all(Path(f).exists() for f in pid_files), "both workers to start their jobs", seconds=120)
    finally:
        runner.kill()
        runner.wait()
    for pid in (int(Path(f).read_text()) for f in pid_files):
        wait_for(lambda pid=pid: process_gone(pid), f"orphaned worker {pid} to end", seconds=30)


# map_ordered: the worker mechanism of collection, rendering and evaluation


class Offset:
    """Per-process state: built once per process, it records its pid and how many items it saw.

    Given ``arrivals`` (a folder), each process's state leaves its pid there and holds its first item
    until ``expected`` processes have arrived, so every worker gets items however slowly the others
    start (a loaded machine can spawn one worker seconds after the first has taken every item).
    """

    def __init__(self, offset: int, arrivals: str = "", expected: int = 1) -> None:
        self.offset, self.seen, self.pid = offset, 0, os.getpid()
        self.arrivals, self.expected = arrivals, expected
        if arrivals:
            (Path(arrivals) / str(self.pid)).touch()

    def add(self, x: int) -> tuple[int, int, int]:
        self.seen += 1
        if self.arrivals and self.seen == 1:
            wait_for(lambda: len(os.listdir(self.arrivals)) >= self.expected, "every worker to start", seconds=120)
        if x == 3:
            time.sleep(0.3)  # finishes after the items behind it: the results still come back in order
        if x < 0:
            raise ValueError(f"negative item {x}")
        return x + self.offset, self.pid, self.seen


@pytest.mark.parametrize("workers", [1, 2])
def test_map_ordered_keeps_the_order_and_builds_state_once_per_process(workers: int, tmp_path: Path) -> None:
    from functools import partial

    state = partial(Offset, 10, str(tmp_path), workers)
    results = map_ordered(Offset.add, JOBS, state, workers=workers, progress=False)
    assert [r[0] for r in results] == [x + 10 for x in JOBS]
    pids = {r[1] for r in results}
    assert len(pids) == workers and (workers == 2 or pids == {os.getpid()})
    for pid in pids:  # each process's state saw its items one after another: built once, reused
        counts = sorted(r[2] for r in results if r[1] == pid)
        assert counts == list(range(1, len(counts) + 1))


@pytest.mark.parametrize("workers", [1, 2])
def test_map_ordered_passes_a_failure_to_the_caller(workers: int) -> None:
    from functools import partial

    with pytest.raises(ValueError, match="negative item -1"):
        map_ordered(Offset.add, [1, -1, 2], partial(Offset, 0), workers=workers, progress=False)


def die_once_at(marks: str, state: Offset, x: int) -> int:
    """Kill this worker process at item ``x`` the first time it is seen (a mark file remembers), then add."""
    mark = Path(marks) / str(x)
    if x in (2, 5) and not mark.exists():
        mark.touch()
        os._exit(1)  # as a segfault or the out-of-memory killer would: no exception, no result
    return x + state.offset


def test_map_ordered_survives_a_dead_worker_and_gives_every_result_once(tmp_path: Path) -> None:
    """A worker that dies mid-item must not hang the map (a multiprocessing.Pool waits for it forever):
    the workers start again and the unfinished items, the dead one's included, run once more."""
    from functools import partial

    items = list(range(8))
    results = map_ordered(partial(die_once_at, str(tmp_path)), items, partial(Offset, 10), workers=2, progress=False)
    assert results == [x + 10 for x in items]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["2", "5"]  # both deaths happened


def test_map_ordered_stops_with_one_line_when_workers_keep_dying() -> None:
    from functools import partial

    with pytest.raises(VantageError, match="rendering: worker processes died twice in a row") as error:
        map_ordered(exit_in_state, [1, 2, 3], partial(Offset, 0), workers=2, desc="rendering", progress=False)
    assert "\n" not in str(error.value)


def exit_in_state(state: Offset, x: int) -> int:
    os._exit(x)


def add_and_mark(marks: str, state: Offset, x: int) -> int:
    """``x + offset``, leaving a mark file per computed item; item 4 fails while ``marks``/stop exists."""
    if x == 4 and (Path(marks) / "stop").exists():
        raise ValueError("stopped at 4")
    (Path(marks) / str(x)).touch()
    return x + state.offset


@pytest.mark.parametrize("workers", [1, 2])
def test_map_ordered_with_a_spool_goes_on_where_a_stopped_map_stopped(workers: int, tmp_path: Path) -> None:
    from functools import partial

    from vantage.spool import spooled

    marks, out = tmp_path / "marks", tmp_path / "out"
    marks.mkdir()
    (marks / "stop").touch()
    items = list(range(8))
    work = partial(add_and_mark, str(marks))
    with pytest.raises(ValueError, match="stopped at 4"), spooled(out, "job") as spool:
        map_ordered(work, items, partial(Offset, 10), workers=workers, progress=False, spool=spool)
    computed = {int(p.name) for p in marks.iterdir() if p.name != "stop"}
    for path in marks.iterdir():
        path.unlink()
    with spooled(out, "job") as spool:
        kept = set(spool.load(len(items)))  # a worker's result still in flight when the map stopped is lost
        assert 0 in kept and kept <= computed and 4 not in kept
        results = map_ordered(work, items, partial(Offset, 10), workers=workers, progress=False, spool=spool)
    assert results == [x + 10 for x in items]
    assert {int(p.name) for p in marks.iterdir()} == set(items) - kept  # only the rest ran
    assert not (tmp_path / ".out.partial").exists()


def test_map_ordered_builds_no_state_when_the_spool_holds_every_result(tmp_path: Path) -> None:
    from vantage.spool import Spool

    spool = Spool(tmp_path)
    for x in range(3):
        spool.put(x, x + 10)
    results = map_ordered(Offset.add, list(range(3)), refuse_state, workers=2, progress=False, spool=spool)
    assert results == [10, 11, 12]


def refuse_state() -> Offset:
    raise AssertionError("a state was built for a map with nothing left to compute")


def test_map_ordered_limits_threads_in_process_and_restores_them() -> None:
    from functools import partial

    import torch

    with torch_threads(2):  # the caller runs two threads; the map one, and the caller's two come back
        seen = map_ordered(threads_seen, [0, 1], partial(Offset, 0), progress=False)
        assert seen == [1, 1] and torch.get_num_threads() == 2
    assert map_ordered(threads_seen, [0, 1], partial(Offset, 0), workers=2, progress=False) == [1, 1]
    with pytest.raises(Exception, match="workers = 0: give at least 1"):
        map_ordered(threads_seen, [0], partial(Offset, 0), workers=0, progress=False)


def threads_seen(state: Offset, _: int) -> int:
    import torch

    return torch.get_num_threads()


def test_torch_threads_are_set_for_the_block_and_restored():
    import torch

    before = torch.get_num_threads()
    inside = 2 if before == 1 else 1
    with torch_threads(inside):
        assert torch.get_num_threads() == inside
    assert torch.get_num_threads() == before
    with torch_threads(None):
        assert torch.get_num_threads() == before


# Config


def test_importing_the_module_does_not_import_ray() -> None:
    code = "import sys, vantage.execution; print('ray' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "False\n"


def test_make_executor_from_config() -> None:
    executor = make_executor(ExecutionConfig(workers=3, env={"A": "b"}))
    assert isinstance(executor, LocalExecutor)
    assert (executor.name, executor.workers, executor.env) == ("local", 3, {"A": "b"})
    executor.close()


def test_config_rejects_unknown_keys_and_bad_values() -> None:
    with pytest.raises(ValidationError, match="extra"):
        ExecutionConfig(executer="ray")
    with pytest.raises(ValidationError):
        ExecutionConfig(workers=0)
    with pytest.raises(ValidationError):
        ExecutionConfig(executor="slurm")
    config = ExecutionConfig.model_validate({"executor": "ray", "ray_address": "auto", "gpus_per_job": 0.5})
    assert (config.executor, config.ray_address, config.gpus_per_job, config.workers) == ("ray", "auto", 0.5, 2)
    with pytest.raises(ValidationError):
        config.workers = 4


# Ray

# In a fresh interpreter, so it does not depend on whether this module's Ray fixture is up.
OWN_RAY_INSTANCE = """
import json, math, ray
from vantage.errors import VantageError
from vantage.execution import RayExecutor
from ray._private.services import find_gcs_addresses
report = {}
if find_gcs_addresses():  # another test's cluster is up (another worker): "auto" would rightly join it
    report["auto"] = None
else:
    try:
        RayExecutor(address="auto")
    except VantageError as exc:
        report["auto"] = str(exc)
try:
    RayExecutor(gpus_per_job=1, num_cpus=1)
except VantageError as exc:
    report["gpu"] = str(exc)
report["after_gpu_error"] = ray.is_initialized()
with RayExecutor(workers=1) as executor:
    report["during"] = ray.is_initialized()
    report["values"] = sorted(o.value for o in executor.run(math.factorial, [3, 4]))
report["after_close"] = ray.is_initialized()
print(json.dumps(report))
"""


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_ray_executor_stops_the_instance_it_started_and_reports_bad_requests() -> None:
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    done = subprocess.run([sys.executable, "-c", OWN_RAY_INSTANCE], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    if report["auto"] is not None:  # None: a cluster of another test was up, which "auto" would join
        assert report["auto"].startswith("cannot join the Ray cluster at 'auto' (ConnectionError: ")
        assert "ray start --head" in report["auto"] and "\n" not in report["auto"]
    assert report["gpu"].startswith("gpus_per_job=1 but the local Ray instance has 0 GPUs")
    assert report["after_gpu_error"] is False
    assert report["during"] is True
    assert report["values"] == [6, 24]
    assert report["after_close"] is False


def test_ray_gives_the_same_results_as_local(ray_instance) -> None:
    with RayExecutor(workers=2) as executor:
        assert values(list(executor.run(square, JOBS))) == {i: x * x for i, x in enumerate(JOBS)}


def test_ray_failing_jobs_are_one_line_errors(ray_instance) -> None:
    with RayExecutor(workers=2) as executor:
        outcomes = by_index(list(executor.run(fail_on_three, [1, 3, 4])))
        [unpicklable] = executor.run(fail_on_three, [UnpicklableJob()])
    assert outcomes[1].error == "ValueError: three is not allowed"
    assert "second line of the message" in outcomes[1].detail
    assert (outcomes[0].value, outcomes[2].value) == (1, 4)
    assert unpicklable.error == "ValueError: invalid literal for int() with base 10: 'not a number'"


def test_ray_keeps_at_most_workers_jobs_in_flight(ray_instance, tmp_path: Path) -> None:
    running = tmp_path / "running"
    running.mkdir()
    # Half a CPU each: Ray alone would run 4 of them at once on its 2 CPUs.
    with RayExecutor(workers=2, cpus_per_job=0.5) as executor:
        counts = values(list(executor.run(count_running, [(str(running), i) for i in range(6)])))
    assert sorted(counts) == list(range(6))
    assert 1 <= max(counts.values()) <= 2


def test_ray_workers_get_the_thread_defaults_and_env(ray_instance) -> None:
    names = ["LP_NUM_THREADS", "OMP_NUM_THREADS", "VANTAGE_TEST_VAR", "MUJOCO_GL", "PYTHONPATH"]
    with RayExecutor(workers=2, env={"VANTAGE_TEST_VAR": "hello"}) as executor:
        got = values(list(executor.run(getenv, names)))
    assert got == {0: "1", 1: "1", 2: "hello", 3: os.environ.get("MUJOCO_GL", "egl"), 4: str(TESTS_DIR)}


@pytest.mark.parametrize("stop", ["leave the loop", "close the executor"])
def test_ray_stopping_early_cancels_running_jobs(ray_instance, tmp_path: Path, stop: str) -> None:
    pid_file = tmp_path / "pid"
    executor = RayExecutor(workers=2)
    outcomes = executor.run(write_pid_and_sleep, ["", str(pid_file)])
    assert next(outcomes).index == 0
    wait_for(pid_file.exists, "the long job to start")
    if stop == "leave the loop":
        outcomes.close()  # what a `break` out of the for loop does
    else:
        executor.close()
    pid = int(pid_file.read_text())
    wait_for(lambda: process_gone(pid), f"Ray worker {pid} to be stopped")
    executor.close()


def test_ray_close_leaves_the_callers_instance_running(ray_instance) -> None:
    executor = make_executor(ExecutionConfig(executor="ray", workers=2))
    assert isinstance(executor, RayExecutor) and executor.name == "ray"
    executor.close()
    assert ray_instance.is_initialized()
    with RayExecutor(workers=1) as again:
        assert values(list(again.run(square, [7]))) == {0: 49}
