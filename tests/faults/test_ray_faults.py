"""Ray workers that raise or die mid-job: the job is marked failed in one line, the others finish."""

from __future__ import annotations

import pytest

from fault_jobs import dies_on_two, raises_on_two
from vantage.execution import LocalExecutor, RayExecutor

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("job", [dies_on_two, raises_on_two])
def test_a_ray_job_that_dies_or_raises_is_failed_and_the_others_finish(ray_instance, job) -> None:
    with RayExecutor(workers=2) as executor:
        outcomes = {o.index: o for o in executor.run(job, [1, 2, 3, 4])}
        again = {o.index: o for o in executor.run(job, [5, 6])}  # the executor still works afterwards
    assert [outcomes[i].value for i in (0, 2, 3)] == [10, 30, 40]
    failed = outcomes[1]
    assert not failed.ok and failed.error and "\n" not in failed.error
    expected = "RuntimeError: injected fault" if job is raises_on_two else "WorkerCrashedError: The worker died"
    assert failed.error.startswith(expected), failed.error
    assert [again[i].value for i in (0, 1)] == [50, 60]


def test_a_local_worker_that_dies_fails_its_job_and_the_others_finish() -> None:
    with LocalExecutor(workers=2) as executor:
        outcomes = {o.index: o for o in executor.run(dies_on_two, [1, 2])}
        again = {o.index: o for o in executor.run(dies_on_two, [3, 4])}
    assert not outcomes[1].ok and "\n" not in outcomes[1].error
    assert [again[i].value for i in (0, 1)] == [30, 40]
