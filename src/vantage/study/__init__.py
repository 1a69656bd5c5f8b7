"""Durable viewpoint studies: one SQLite file per study, ask/tell that survives ``kill -9``.

A study holds its config, every suggestion (id, view, strategy, round, state pending/done/failed),
every observation (successes out of trials) and GP snapshots for plots. The optimizer is
stateless between calls: each ``suggest`` rebuilds the strategy from the stored records and asks
it, so a reopened study continues exactly where it stopped (every random choice is seeded by the
config seed and the number of views suggested so far).

:class:`Study` is a thin façade over four parts: the file (:mod:`~vantage.study.store`: schema,
writer lock, transactions, rows), the input checks (:mod:`~vantage.study.validation`), the export
(:mod:`~vantage.study.export`) and the optimizer (:mod:`vantage.optim`: the strategy, the
stopping rules).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from vantage.errors import VantageError
from vantage.optim.selection import choose
from vantage.optim.stopping import StopState, strategy_stopping
from vantage.optim.strategies import Observation, Strategy, make_strategy, strategy_class
from vantage.study.export import CSV_COLUMNS, trials_csv, write_export
from vantage.study.records import MANUAL, RigConfig, StudyConfig, Trial, ViewResult
from vantage.study.store import FORMAT, SCHEMA_VERSION, StudyLock, StudyStore
from vantage.study.validation import parse_count, plan_observations, validate_result

__all__ = [
    "CSV_COLUMNS",
    "FORMAT",
    "MANUAL",
    "SCHEMA_VERSION",
    "RigConfig",
    "Study",
    "StudyConfig",
    "StudyLock",
    "Trial",
    "ViewResult",
    "parse_count",
    "trials_csv",
    "validate_result",
]


class Study:
    """A durable ask/tell study stored in one SQLite file. Use :meth:`create` or :meth:`open`."""

    def __init__(self, store: StudyStore) -> None:
        self._store = store
        self.path, self.config = store.path, store.config
        self.rig = store.config.rig.rig()

    # ------------------------------------------------------------------ open / create / close

    @classmethod
    def create(cls, path: str | Path, config: StudyConfig) -> Study:
        """Create a new study file holding ``config`` (refuses to overwrite anything), open for writing."""
        return cls(StudyStore.create(Path(path), config))

    @classmethod
    def open(cls, path: str | Path, write: bool = True) -> Study:
        """Open an existing study, for writing (exclusive: one writer at a time) or read-only."""
        return cls(StudyStore.open(Path(path), write))

    def close(self) -> None:
        """Close the file and release the writer lock (if held)."""
        self._store.close()

    def __enter__(self) -> Study:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ reading

    def trials(self) -> list[Trial]:
        """Every suggestion with its outcome, by id."""
        return self._store.trials()

    def trial(self, trial_id: int) -> Trial:
        """The suggestion ``trial_id`` (a one-line error if there is none)."""
        for t in self.trials():
            if t.id == trial_id:
                return t
        raise VantageError(f"unknown suggestion id {trial_id} in {self.path.name}: see `vantage study status`")

    def snapshots(self) -> list[dict[str, object]]:
        """The GP snapshots stored per BO round, oldest first."""
        return self._store.snapshots()

    @property
    def strategy_class(self) -> type[Strategy]:
        """The registered class of the study's strategy (its facts: grouped, single_round, …)."""
        return strategy_class(self.config.optimizer.strategy)

    def strategy(self) -> Strategy:
        """The study's strategy with its state rebuilt from the stored records."""
        strat = make_strategy(self.config.optimizer)
        trials = self.trials()
        done = [t for t in trials if t.state == "done" and t.successes is not None and t.trials is not None]
        observations = _observations(done)
        pending = [t for t in trials if t.state == "pending"]
        n_suggested = sum(1 for t in trials if t.strategy != MANUAL)
        strat.restore(observations, [t.view for t in pending], n_suggested, [t.context for t in pending])
        return strat

    def best(self) -> Trial | None:
        """The done trial with the highest success rate (ties: more trials, then the earlier id)."""
        chosen = self.selection("best_observed")
        return None if chosen is None else chosen[0]

    def selection(self, rule: str | None = None) -> tuple[Trial, float, str] | None:
        """The trial to deploy, its estimated success and the rule used (``rule``, else the config's).

        ``best_observed`` is :meth:`best`; ``posterior_mean`` fits the strategy's GP to the done trials
        and takes the one whose posterior mean is highest (a grouped strategy's fine-tunes cover several
        views, so it keeps ``best_observed``). None before any observation.
        """
        done = [t for t in self.trials() if t.state == "done" and t.trials]
        if not done:
            return None
        opt = self.config.optimizer
        rule = self.strategy_class.choice_rule(rule or opt.selection)
        pool = make_strategy(opt).final_pool(_observations(done))  # a set study: its last stage's fine-tunes
        done = [done[i] for i in pool]
        pick = choose(_observations(done), rule, opt.gp, opt.model, seed=opt.seed, threads=opt.torch_threads)
        return done[pick.index], pick.estimate, pick.rule

    def stopping(self) -> StopState:
        """The stopping rules' state over the completed rounds (a round with a pending view is not)."""
        rounds: dict[int, list[Trial]] = {}
        for t in self.trials():
            if t.strategy != MANUAL:
                rounds.setdefault(t.round, []).append(t)
        completed = []
        for r in sorted(rounds):
            if any(t.state == "pending" for t in rounds[r]):
                break
            completed.append([t.success_rate for t in rounds[r] if t.state == "done"])
        return strategy_stopping(completed, self.strategy())

    # ------------------------------------------------------------------ writing

    def suggest(self, q: int | None = None) -> list[Trial]:
        """Ask the strategy for ``q`` more views (default: its config's) and store them as a new round."""
        self._store.require_writer()
        strat = self.strategy()
        views = strat.ask(q)
        if not views:
            return []
        # a grouped strategy's views are one fine-tune together: one group id for all of them
        contexts = strat.contexts_of_last_ask(len(views))
        ids = set(self._store.add_round(views, strat.name, strat.grouped, strat.last_fit, contexts))
        return [t for t in self.trials() if t.id in ids]

    def observe(self, trial_id: int, successes: object, trials: object) -> list[Trial]:
        """Record one result; see :meth:`observe_many`."""
        return self.observe_many([{"id": trial_id, "successes": successes, "trials": trials}])

    def observe_many(self, rows: Iterable[dict[str, object]]) -> list[Trial]:
        """Record results ``{"id", "successes", "trials"}`` (or ``{"view": [h, v], …}`` for a view of your own).

        With objective views in the config, a row may give ``{"id", "per_view": [{"view", "successes",
        "trials"}, …]}`` instead: one result per objective view, stored with the trial; its sums are the
        trial's result.

        All rows are validated first and written in one transaction: a bad row writes nothing.
        Repeating an identical observation is a no-op (so a retried upload is safe); a second
        observation of the same id with other numbers is an error. For a grouped strategy (vr) a
        result applies to the whole group (one fine-tune on all of its views).
        """
        self._store.require_writer()
        objective = self.config.objective_viewpoints()
        planned, manual, per_view = plan_observations(rows, self.trials(), self.path.name, objective)
        if self.config.optimizer.model == "composite":
            told = set(planned) - set(per_view)
            if told or manual:
                raise VantageError(
                    f"{self.path.name} fits the composite model, which needs every result per view: "
                    "observe --from a .json list of {id, per_view} rows"
                )
        changed = set(self._store.add_observations(planned, manual, per_view))
        return [t for t in self.trials() if t.id in changed]

    def fail(self, trial_id: int) -> Trial:
        """Mark a pending suggestion failed (it could not be evaluated); it stops being pending."""
        self._store.require_writer()
        trial = self.trial(trial_id)
        if trial.state == "done":
            raise VantageError(f"suggestion {trial_id} already has an observation: it cannot fail")
        if trial.state == "pending":
            self._store.fail_group(trial.group)
        return self.trial(trial_id)

    # ------------------------------------------------------------------ export

    def summary(self) -> dict[str, object]:
        """Everything a person needs: config, every trial, the best one and the stopping rules' state."""
        best = self.best()
        trials = self.trials()
        return {
            "store": self.path.name,
            "config": json.loads(self.config.model_dump_json()),
            "counts": {s: sum(t.state == s for t in trials) for s in ("pending", "done", "failed")},
            "trials": [t.as_dict() for t in trials],
            "best": best.as_dict(self.rig) if best else None,
            "stopping": self.stopping().as_dict(),
        }

    def export(self, out: str | Path, fmt: str | None = None) -> Path:
        """Write the study to JSON (summary + GP snapshots) or CSV (one row per trial), by ``fmt`` or suffix."""
        return write_export(out, self.summary(), self.snapshots(), self.trials(), self.rig, fmt)


def _observations(trials: Iterable[Trial]) -> list[Observation]:
    """What the strategy and the selection are told of done trials: their counts, per view where stored."""
    return [Observation(t.view, t.successes, t.trials, t.per_view, t.context) for t in trials]
