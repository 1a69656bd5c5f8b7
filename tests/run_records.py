"""What a `vantage run` did, read back from its results and work log (shared by the pipeline and fault tests)."""

from __future__ import annotations

import collections
from pathlib import Path

from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.run_results import FinalSummary, RunResults


def observed(results: RunResults) -> list[tuple]:
    """What a study observed, in suggestion order: (views, successes, trials, state) per fine-tune."""
    return [(tuple(t.views), t.successes, t.trials, t.state) for s in results.strategies for t in s.trials]


def finals(results: RunResults) -> list[FinalSummary | None]:
    """The final evaluations of π0 and of each strategy's selection."""
    return [results.base.final, *[s.final for s in results.strategies]]


def done_work(run_dir: Path) -> collections.Counter:
    """How often each piece of work (kind, key) was actually done in ``run_dir``."""
    return collections.Counter((w["kind"], w["key"]) for w in RunDir(run_dir).work())
