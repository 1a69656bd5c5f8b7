"""The results of a ``vantage run`` as typed models, and the one loader of ``results.json``.

``RunResults`` holds a run: its evaluation protocol, π0's final evaluation (``base``), one
``StrategyResult`` per compared strategy (its trials, its best trial, the final evaluation of the
selection, GP snapshots for the figures), Tables 1 and 2 and the work done. ``pipeline/assembly.py``
builds it, ``pipeline/results.py`` computes its cells and tables, ``report/`` and the benchmarks read
it. Every model keeps keys it does not know (``extra="allow"``) and gives every field a default, so
results written by older versions, or by a run still in progress, load and report what they hold.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from vantage.errors import VantageError, validation_message

FORMAT = "vantage-run"  # the results file's format tag
VERSION = 1  # and its version: a reader refuses newer ones
RESULTS_FILE = "results.json"  # its name in a run folder

View = tuple[float, float]


class _Record(BaseModel):
    """A part of the results: keeps unknown keys, dumps to JSON."""

    model_config = ConfigDict(extra="allow")

    def as_json(self) -> dict[str, Any]:
        """The JSON-able dict of every field (defaults included) and of any extra key it was loaded with."""
        return self.model_dump(mode="json")


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


class Cell(_Record):
    """A table cell: mean success over cameras with the 95% interval of its scene design (``low``,
    ``high``; ``method`` says which, :mod:`vantage.intervals`).

    Results written before the Wilson interval carry a normal half-width ``ci95`` instead; results
    written before scene designs have no ``method`` (their interval is Wilson's, their scenes shared).
    """

    successes: int | None = None
    trials: int | None = None
    mean: float | None = None
    low: float | None = None
    high: float | None = None
    ci95: float | None = None
    stderr: float | None = None
    method: str | None = None

    def rate(self) -> float | None:
        """The mean (else successes/trials) as a finite rate; None when neither is there."""
        if self.mean is not None:
            return _finite(self.mean)
        if self.trials:
            return (self.successes or 0) / self.trials
        return None

    def interval(self) -> tuple[float, float] | None:
        """(low, high) when both are recorded and finite."""
        low, high = _finite(self.low), _finite(self.high)
        return None if low is None or high is None else (low, high)


class ViewCount(_Record):
    """Successes out of trials at one final view (h, v) in degrees."""

    view: View
    successes: int = 0
    trials: int = 0


class PathCount(_Record):
    """Successes out of trials along one moving-camera path (named by its label)."""

    path: str = "?"
    successes: int = 0
    trials: int = 0


class Difference(_Record):
    """A paired difference of success (this policy − the reference) with its 95% interval."""

    mean: float | None = None
    low: float | None = None
    high: float | None = None
    stderr: float | None = None
    clusters: int | None = None
    method: str | None = None
    p_value: float | None = None

    def excludes_zero(self) -> bool:
        """Whether the interval lies wholly above or below 0."""
        return self.low is not None and self.high is not None and (self.low > 0 or self.high < 0)


class PairedDifferences(_Record):
    """A policy's final evaluation minus π0's, row by row, on the same cameras, rollouts and scenes."""

    default: Difference | None = None
    views: Difference | None = None
    dynamic: Difference | None = None


class FinalSummary(_Record):
    """One policy's final evaluation: the default view, the final views (Θ) and the moving paths."""

    default: Cell | None = None
    views: Cell | None = None
    dynamic: Cell | None = None
    per_view: list[ViewCount] = []
    per_path: list[PathCount] = []
    #: paired differences against π0 on the same cameras and scenes (None for π0 itself)
    vs_base: PairedDifferences | None = None


class TrialResult(_Record):
    """One fine-tune of a strategy: its view(s) (several for a VR group), state and search success."""

    id: int | None = None
    round: int | None = None
    views: list[View] = []
    #: how many of ``views`` (the first ones) a set strategy had chosen before: the set this trial extends
    context: int = 0
    state: str = "?"
    successes: int | None = None
    trials: int | None = None
    rate: float | None = None
    policy: str | None = None

    @property
    def searched(self) -> list[View]:
        """The views this trial searched (all of ``views`` but the set it extends)."""
        return self.views[self.context :]

    def done_rate(self) -> float | None:
        """The success rate of a done trial (``rate``, else successes/trials); None while unknown."""
        if self.state != "done":
            return None
        if self.rate is not None:
            return _finite(self.rate)
        return (self.successes or 0) / self.trials if self.trials else None


class StrategyBudget(_Record):
    """What a strategy's search cost: fine-tunes, the views (and demonstrations) recorded for them, and
    the CPU time of its work (its fine-tunes, their evaluations and its views' renders, counted in full
    for every strategy that used a shared job; ``None`` where the work log has no timing)."""

    finetunes: int = 0
    views: int = 0
    demos: int | None = None
    cpu_minutes: float | None = None
    #: of the fine-tunes, those answered from a recorded landscape (``study.recorded``): their CPU time
    #: was spent when it was recorded and is not in ``cpu_minutes``
    recorded: int = 0


class StrategyResult(_Record):
    """A compared strategy: its trials in suggestion order, its best trial and its selection's final."""

    name: str = "?"
    strategy: str = "?"
    store: str | None = None
    trials: list[TrialResult] = []
    #: the trial the selection rule chose (its fine-tune had the final evaluation)
    best: TrialResult | None = None
    #: which rule chose it (best_observed, posterior_mean) and the success it estimated there
    selection: str | None = None
    estimate: float | None = None
    final: FinalSummary | None = None
    #: GP posterior snapshots per round (grids and arrays for the figures; checked where drawn)
    snapshots: list[dict[str, Any]] = []
    #: what its search cost (results written before it was recorded have none)
    budget: StrategyBudget | None = None
    #: with ``seeds``: the compare entry this column repeats, and its training and strategy seed
    column: str | None = None
    seed: int | None = None

    def done_trials(self) -> int:
        """How many of the trials are done."""
        return sum(1 for t in self.trials if t.state == "done")


class PlanResult(_Record):
    """A camera-plan column: its plan (a camera per demonstration), its one fine-tune and that fine-tune's final."""

    name: str = "?"
    #: the plan as drawn: kind (uniform, stair, peer), demos, views per demo, seed
    cameras: dict[str, Any] = {}
    policy: str | None = None
    final: FinalSummary | None = None
    #: demonstrations rendered for it (demos × views per demo) and the CPU minutes of its work
    demos: int | None = None
    cpu_minutes: float | None = None
    #: with ``seeds``: the camera_plans entry this column repeats, and its seed
    column: str | None = None
    seed: int | None = None


class BaseResult(_Record):
    """π0: the path of its policy and its final evaluation."""

    label: str = "base"
    policy: str | None = None
    final: FinalSummary | None = None


class EvaluationSummary(_Record):
    """The evaluation protocol of the run: search views and rollouts, final views, paths and seeds."""

    views: list[View] = []
    rollouts: int | None = None
    final_views: list[View] = []
    final_rollouts: int | None = None
    final_default_rollouts: int | None = None
    paths: list[str] = []
    seed: int | None = None
    final_seed: int | None = None
    #: per_view or shared (results written before scene designs: shared, recorded as None)
    scenes: str | None = None


class ResultTable(_Record):
    """Table 1 or 2: one column per policy, one row per camera setting, a cell (or None) at each."""

    title: str = ""
    columns: list[str] = []
    rows: list[str] = []
    cells: list[list[Cell | None]] = []


class Tables(_Record):
    """Table 1 (base, grid, standard, vantage) and Table 2 (VR against vantage); None until built."""

    table1: ResultTable | None = None
    table2: ResultTable | None = None

    def get(self, key: str) -> ResultTable | None:
        """The table named ``table1`` or ``table2``."""
        return {"table1": self.table1, "table2": self.table2}[key]


class WorkCount(_Record):
    """Jobs of one kind actually done in the run folder, with their summed seconds."""

    count: int = 0
    seconds: float = 0.0


class SeedColumn(_Record):
    """One compared entry over seeds: success over Θ per seed, their mean with a t interval over seeds,
    and its difference from the reference entry (the same scenes in every seed) per seed and over seeds."""

    column: str = "?"
    seeds: list[int] = []
    per_seed: list[float | None] = []
    over_seeds: Difference | None = None
    vs_reference_per_seed: list[float | None] = []
    vs_reference: Difference | None = None


class SeedSummary(_Record):
    """A run with ``seeds``: every entry over its seeds, against ``reference``."""

    reference: str = "?"
    seeds: list[int] = []
    columns: list[SeedColumn] = []


class RunResults(_Record):
    """Everything a run produced, as written to ``results.json``."""

    format: str = FORMAT
    version: int = VERSION
    name: str | None = None
    task: str | None = None
    created: str | None = None
    finished: str | None = None
    config: dict[str, Any] | None = None
    evaluation: EvaluationSummary = EvaluationSummary()
    base: BaseResult = BaseResult()
    strategies: list[StrategyResult] = []
    #: camera-plan columns (``camera_plans`` in the config), none in results written before them
    plans: list[PlanResult] = []
    tables: Tables = Tables()
    #: a run with ``seeds``: each entry over the seeds (None without)
    seeds: SeedSummary | None = None
    work: dict[str, WorkCount] = {}
    wall_seconds: float | None = None
    sittings: list[dict[str, Any]] = []

    @classmethod
    def of(cls, data: RunResults | Mapping[str, Any]) -> RunResults:
        """``data`` as results: a model as it is, a dict (as in ``results.json``) validated."""
        if isinstance(data, RunResults):
            return data
        try:
            return cls.model_validate(dict(data))
        except ValidationError as exc:
            raise VantageError(f"results: {validation_message(exc)}") from None


def load_results(run_dir: str | os.PathLike[str]) -> RunResults:
    """Read ``run_dir/results.json`` (or the given file) and check it is a vantage-run results file."""
    path = Path(run_dir)
    if path.is_dir() or not path.suffix:
        path = path / RESULTS_FILE
    if not path.is_file():
        raise VantageError(f"no results file {path}: run `vantage run` into this folder first, or give the run folder")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VantageError(f"{path} is not readable JSON ({exc}): rerun `vantage run` to write it again") from None
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt != FORMAT:
        raise VantageError(
            f"{path} is not a vantage-run results file (format {fmt!r}): give the results.json that `vantage run` wrote"
        )
    version = data.get("version")
    if not isinstance(version, int) or version > VERSION:
        raise VantageError(
            f"{path} has results version {version!r}, this vantage reads version {VERSION}: upgrade vantage"
        )
    try:
        return RunResults.model_validate(data)
    except ValidationError as exc:
        raise VantageError(f"{path}: {validation_message(exc)}: rerun `vantage run` to write it again") from None
