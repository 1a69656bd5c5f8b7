"""What a `vantage run` did, read back from its results and work log (shared by the pipeline and fault tests)."""

from __future__ import annotations

import collections
from pathlib import Path

from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.run_results import FinalSummary, RunResults

#: the tiny run of the pipeline and fault tests: 2 demos, 32 px, 4 training and 3 fine-tune steps,
#: 2 objective views × 1 rollout, 2 initial views + 1 BO round of 1, every moving path
TINY = {
    "name": "tiny",
    "task": "Lift",
    "image_size": 32,
    "demos": {"episodes": 2, "seed": 0},
    "policy": {"family": "bc", "preset": "cpu", "steps": 4, "overrides": {"crop": None}},
    "finetune": {"steps": 3},
    "evaluation": {"views": [[0, 0], [45, 15]], "rollouts": 1, "horizon": 8, "dynamic": True},
    "study": {"strategy": "vantage", "n_init": 2, "rounds": 1, "q": 1},
    "execution": {"executor": "local", "workers": 2},
}


def observed(results: RunResults) -> list[tuple]:
    """What a study observed, in suggestion order: (views, successes, trials, state) per fine-tune."""
    return [(tuple(t.views), t.successes, t.trials, t.state) for s in results.strategies for t in s.trials]


def finals(results: RunResults) -> list[FinalSummary | None]:
    """The final evaluations of π0 and of each strategy's selection."""
    return [results.base.final, *[s.final for s in results.strategies]]


def done_work(run_dir: Path) -> collections.Counter:
    """How often each piece of work (kind, key) was actually done in ``run_dir``."""
    return collections.Counter((w["kind"], w["key"]) for w in RunDir(run_dir).work())
