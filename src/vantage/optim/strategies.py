"""Viewpoint-search strategies behind one ask/tell interface.

``ask(q)`` returns views to fine-tune on (and marks them pending); ``tell(view, successes,
trials)`` records the success of the policy fine-tuned on that view. A strategy's state is only
its observations, its pending views and how many views it has suggested, so a study store can
rebuild it exactly (:meth:`Strategy.restore`); every random choice is seeded by
``(config.seed, number of views suggested so far)``, so the same history gives the same asks.

Strategies (the paper's method and its baselines, Sec. IV):

* ``vantage``: an initial design (seeded random views as in the paper, or scrambled Sobol), then
  a GP with SE kernel and batch q-UCB with the pending views as ``X_pending``.
* ``random``: seeded uniform random views (the paper's "standard" fine-tuning).
* ``grid``: a cell-centred grid with as many views as the budget, in space-filling order.
* ``default``: the default view only (the base policy π0, nothing to search).
* ``vr``: viewpoint randomization: each ask is one fine-tune on ``vr_views`` random views at once.
* ``grid_set``: one fine-tune on ``vr_views`` space-filling views at once (grid-K, VR's fair twin).
* ``vantage_set``: K views chosen one stage at a time; stage k runs ``vantage`` over θ, each θ
  fine-tuned on D0 ∪ D_S ∪ Dθ with S the views the earlier stages chose (always from π0).
* ``vantage_cover``: K views from one ``vantage`` search of single-view fine-tunes: the K whose
  per-view results together cover the objective's views best (:mod:`vantage.optim.coverage`),
  then one fine-tune on all K.

Strategies register themselves with :func:`register_strategy` and carry their own facts (see
:class:`Strategy`); configs, the CLI, the study store and the reports read those facts from the
registry, so a new strategy is one class in one file.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar, Literal, TypeVar

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.optim.acquisition import AcquisitionConfig, optimize_qucb
from vantage.optim.composite import cell_features, composite_domain
from vantage.optim.coverage import CoverageRule, greedy_cover, per_view_rates
from vantage.optim.models import GPConfig, posterior_snapshot
from vantage.optim.observations import Observation, ViewResult
from vantage.optim.space import (
    DEGREE_SCALE,
    VIEW_DECIMALS,
    dense_domain,
    derived_seed,
    design_points,
    farthest_point_order,
    round_view,
    space_filling_grid,
    unit_to_views,
    views_to_unit,
)
from vantage.optim.stopping import StoppingConfig
from vantage.optim.surrogate import SelectionRule, SurrogateName, fit_surrogate
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

_REGISTRY: dict[str, type[Strategy]] = {}
S = TypeVar("S", bound="type[Strategy]")


def register_strategy(cls: S) -> S:
    """Class decorator: make ``cls`` available by its ``name`` to configs, the CLI and ``vantage run``."""
    if not cls.name or not cls.name.replace("_", "").isalnum():
        raise VantageError(f"strategy class {cls.__name__} needs a name of letters, digits and underscores")
    known = _REGISTRY.get(cls.name)
    if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        raise VantageError(f"strategy name {cls.name!r} is taken by {known.__qualname__}: rename {cls.__qualname__}")
    _REGISTRY[cls.name] = cls
    return cls


def strategy_names() -> tuple[str, ...]:
    """Every registered strategy's name, in registration order."""
    return tuple(_REGISTRY)


def strategy_class(name: str) -> type[Strategy]:
    """The registered strategy called ``name`` (a one-line error naming the choices otherwise)."""
    if name not in _REGISTRY:
        raise VantageError(f"unknown strategy {name!r}: choose one of {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def known_strategy(name: object) -> type[Strategy] | None:
    """The registered class called ``name``, or None (results written by a strategy not registered here)."""
    return _REGISTRY.get(str(name))


def table_strategies(table: str) -> tuple[str, ...]:
    """The registered strategies that ``table`` ("table1" or "table2") compares, in column order."""
    chosen = [cls for cls in _REGISTRY.values() if table in cls.tables]
    return tuple(cls.name for cls in sorted(chosen, key=lambda cls: cls.table_order))


class StrategyConfig(BaseModel):
    """Everything that decides which views a study suggests (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    strategy: str = Field("vantage", description="a registered strategy's name (strategy_names())")
    q: int = Field(4, ge=1, le=64, description="views per round")
    n_init: int = Field(4, ge=1, le=256, description="views of the initial design (vantage)")
    init: Literal["random", "sobol"] = "sobol"
    seed: int = Field(0, ge=0)
    budget: int | None = Field(None, ge=1, description="total evaluations (needed by grid)")
    vr_views: int = Field(8, ge=1, le=256, description="views per fine-tune (vr)")
    candidates: list[tuple[float, float]] | None = Field(None, description="finite set of views (h, v) in degrees")
    gp: GPConfig = GPConfig()
    acquisition: AcquisitionConfig = AcquisitionConfig()
    stopping: StoppingConfig = StoppingConfig()
    torch_threads: int | None = Field(
        1, ge=1, description="torch threads while fitting and optimizing (None: leave torch's setting)"
    )
    selection: SelectionRule = Field(
        "best_observed",
        description="the final choice: best_observed (the paper's), posterior_mean or posterior_lcb (the GP's)",
    )
    model: SurrogateName = Field(
        "scalar", description="scalar: a GP on each fine-tune's mean success; composite: a GP on its per-view counts"
    )
    set_size: int = Field(2, ge=1, le=16, description="K, the views a set strategy chooses (vantage_set)")
    stage_budget: int | None = Field(None, ge=1, description="fine-tunes per stage of a set strategy (vantage_set)")
    stage_start: Literal["design", "previous"] = Field(
        "design",
        description="how a set strategy's stage after the first begins: its own space-filling design of n_init "
        "views, or the n_init best views of the stage before (vantage_set)",
    )
    coverage: CoverageRule = Field(
        "max",
        description="how vantage_cover predicts a set's per-view success from its members': max (each view as "
        "its best member) or noisy_or (members lift a view independently)",
    )

    @field_validator("strategy")
    @classmethod
    def _registered(cls, value: str) -> str:
        try:
            strategy_class(value)
        except VantageError as exc:
            raise ValueError(str(exc)) from None
        return value

    @field_validator("candidates")
    @classmethod
    def _candidates_in_theta(cls, value: list[tuple[float, float]] | None) -> list[tuple[float, float]] | None:
        if value is None:
            return None
        if not value:
            raise ValueError("candidates is empty: give at least one view or leave it out")
        views = [Viewpoint(h, v) for h, v in value]  # raises on a view outside Θ
        return [(round(x.h, VIEW_DECIMALS), round(x.v, VIEW_DECIMALS)) for x in views]

    @model_validator(mode="after")
    def _grid_needs_budget(self) -> StrategyConfig:
        cls = strategy_class(self.strategy)
        if cls.needs_budget and self.budget is None:
            raise ValueError(f"strategy {self.strategy} needs a budget (the number of views it lays out)")
        if cls.builds_set and self.stage_budget is None:
            raise ValueError(f"strategy {self.strategy} needs a stage_budget (the fine-tunes each of its stages gets)")
        return self


#: Named presets. ``paper``: the paper's exact settings (4 random initial views, β = 0.3, q = 4,
#: a learned homoskedastic noise as in the reference code). ``vantage``: this toolkit's defaults,
#: chosen with ``benchmarks/sample_efficiency.py`` (see docs/optimizer.md).
PRESETS: dict[str, dict[str, object]] = {
    "vantage": {},
    "paper": {"init": "random", "n_init": 4, "q": 4, "gp": {"noise": "learned"}, "acquisition": {"beta": 0.3}},
}


def preset_config(name: str, **overrides: object) -> StrategyConfig:
    """A :class:`StrategyConfig` from a named preset, with ``overrides`` (nested dicts merge)."""
    if name not in PRESETS:
        raise VantageError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
    merged: dict[str, object] = {k: dict(v) if isinstance(v, dict) else v for k, v in PRESETS[name].items()}
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}  # type: ignore[dict-item]
        else:
            merged[key] = value
    return StrategyConfig.model_validate(merged)


class Strategy(ABC):
    """One viewpoint-search strategy: ``ask`` views, ``tell`` their success.

    A subclass sets ``name``, implements :meth:`_propose`, states its facts below where they differ
    from the defaults, and is made available by :func:`register_strategy`:

    * ``grouped``: each ask is *one* fine-tune on all its views together (viewpoint randomization),
      not one fine-tune per view; the store gives the views one group and a run one job.
    * ``single_round``: it has nothing to search; a run asks it once (the default view's π0).
    * ``needs_budget``: it lays out ``config.budget`` views in advance (a grid).
    * ``builds_set``: it chooses a set of views stage by stage; each suggestion's fine-tune also
      trains on the views chosen so far (:attr:`last_context`, stored with the suggestion).
    * ``set_stages``: for a set strategy, whether its search runs once per view of the set
      (``"per_view"``) or once (``"one"``); ``final_round``: after its search it asks once more,
      for the fine-tune on the set it chose.
    * ``surrogate``: it fits a model of the landscape (:meth:`fit_model`); the stopping rules read
      it and each BO round stores a posterior snapshot for the report's maps.
    * ``tables``: which of the paper's tables compare it: ``"table1"`` (one view per fine-tune)
      and/or ``"table2"`` (viewpoint randomization against the method).
    * ``table_order``: its place among a table's columns (ascending; the method last).
    * ``column``: its column header in Table 1 (default: its name).
    * ``colour``: its matplotlib colour in the convergence figures.
    """

    name: ClassVar[str] = ""
    grouped: ClassVar[bool] = False
    single_round: ClassVar[bool] = False
    needs_budget: ClassVar[bool] = False
    builds_set: ClassVar[bool] = False
    set_stages: ClassVar[Literal["per_view", "one"]] = "per_view"
    final_round: ClassVar[bool] = False
    surrogate: ClassVar[bool] = False
    tables: ClassVar[tuple[str, ...]] = ()
    table_order: ClassVar[int] = 50
    column: ClassVar[str] = ""
    colour: ClassVar[str] = "tab:gray"

    @classmethod
    def column_label(cls) -> str:
        """The strategy's column header in the paper's tables."""
        return cls.column or cls.name

    def __init__(self, config: StrategyConfig) -> None:
        self.config = config
        self.observations: list[Observation] = []
        self.pending: list[Viewpoint] = []
        self.n_suggested = 0
        self.last_fit: dict[str, object] | None = None  # GP snapshot of the last BO step, for plots
        #: the views the last ask's fine-tunes also train on (a set strategy's S; empty otherwise)
        self.last_context: tuple[Viewpoint, ...] = ()
        self._asked_context: dict[Viewpoint, tuple[Viewpoint, ...]] = {}  # pending view -> its context
        self._candidates = [Viewpoint(h, v) for h, v in config.candidates] if config.candidates else None

    # ------------------------------------------------------------------ state

    def restore(self, observations: Sequence[Observation], pending: Sequence[Viewpoint], n_suggested: int) -> None:
        """Rebuild the state of a strategy from a study store's records."""
        self.observations = list(observations)
        self.pending = list(pending)
        self.n_suggested = int(n_suggested)

    def tell(self, view: Viewpoint, successes: int, trials: int, per_view: Sequence[ViewResult] = ()) -> None:
        """Record ``successes`` out of ``trials`` for the policy fine-tuned on ``view`` (``per_view``: by view)."""
        if trials < 1 or successes < 0 or successes > trials:
            raise VantageError(f"impossible result {successes}/{trials}: need 0 ≤ successes ≤ trials, trials ≥ 1")
        if per_view and (sum(r.successes for r in per_view), sum(r.trials for r in per_view)) != (successes, trials):
            raise VantageError(f"per-view results do not add up to {successes}/{trials}: give their sums")
        context = self._asked_context.pop(round_view(view), ())
        self._drop_pending(view)
        self.observations.append(Observation(round_view(view), int(successes), int(trials), tuple(per_view), context))

    def fail(self, view: Viewpoint) -> None:
        """Forget a pending view that could not be evaluated."""
        self._asked_context.pop(round_view(view), None)
        self._drop_pending(view)

    def _drop_pending(self, view: Viewpoint) -> None:
        view = round_view(view)
        if view in self.pending:
            self.pending.remove(view)

    def ask(self, q: int | None = None) -> list[Viewpoint]:
        """The next views to evaluate (they become pending until told or failed)."""
        q = self.config.q if q is None else int(q)
        if q < 1:
            raise VantageError(f"q = {q} asks for no views: give q ≥ 1")
        seed = derived_seed(self.config.seed, self.n_suggested)
        with torch_threads(self.config.torch_threads):
            views = [round_view(v) for v in self._propose(q, seed)]
        self.pending.extend(views)
        self.n_suggested += len(views)
        self._asked_context.update((v, self.last_context) for v in views)
        return views

    @abstractmethod
    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        """``q`` new views (fewer, or none, when the strategy has no more), with ``seed`` for any random choice."""

    def fit_model(self, seed: int = 0):
        """The surrogate of the success landscape on the observations; None for a strategy without one."""
        return None

    def exhausted(self) -> bool:
        """Whether the strategy has suggested all it ever will (one without a fixed budget never has: another
        ask gives new views, e.g. another random set for ``vr``)."""
        return False

    def search_domain(self) -> torch.Tensor:
        """ν of the views the strategy may suggest: its candidate set, else a dense grid over Θ."""
        return views_to_unit(self._candidates) if self._candidates is not None else dense_domain()

    # ------------------------------------------------------------------ helpers

    def best(self) -> Observation | None:
        """The observation with the highest success rate (ties: more trials, then earlier)."""
        if not self.observations:
            return None
        return max(self.observations, key=lambda o: (o.rate, o.trials, -self.observations.index(o)))

    def final_pool(self, observations: Sequence[Observation]) -> list[int]:
        """Which of ``observations`` the final choice may take (their indices): all of them here."""
        return list(range(len(observations)))

    def _unused_candidates(self, extra: Sequence[Viewpoint] = ()) -> list[Viewpoint]:
        """The candidates not yet observed or pending (all of them once every one has been used).

        A repeated candidate would spend budget on a view already known: in a run, the same
        fine-tune and the same evaluation seeds, so the same result.
        """
        assert self._candidates is not None
        used = set(self.pending) | {o.view for o in self.observations} | set(extra)
        unused = [c for c in self._candidates if c not in used]
        return unused or list(self._candidates)

    def _space_filling(self, n: int) -> list[Viewpoint]:
        """``n`` space-filling views: the candidates in farthest-point order from the one nearest Θ's
        centre, or else Θ's cell-centred grid of ``n`` views in that order."""
        if self._candidates is None:
            return space_filling_grid(n)
        nu = views_to_unit(self._candidates).numpy()
        centre = int(np.argmin(np.linalg.norm(nu - 0.5, axis=1)))
        return [self._candidates[i] for i in farthest_point_order(nu, centre)][:n]

    def _random_views(self, start: int, q: int) -> list[Viewpoint]:
        if self._candidates is not None:
            pool = self._unused_candidates()
            rng = np.random.default_rng(derived_seed(self.config.seed, 1, start))
            idx = rng.choice(len(pool), size=min(q, len(pool)), replace=False)
            return [pool[i] for i in idx]
        return unit_to_views(design_points("random", start + q, self.config.seed)[start:])

    def _snap(self, views: Sequence[Viewpoint]) -> list[Viewpoint]:
        """Map views to the nearest unused candidates (identity without a candidate set)."""
        if self._candidates is None:
            return list(views)
        cand = views_to_unit(self._candidates).numpy() * DEGREE_SCALE
        used = {v for v in self.pending} | {o.view for o in self.observations}
        out: list[Viewpoint] = []
        for view in views:
            d = np.linalg.norm(cand - np.array(view.to_unit()) * DEGREE_SCALE, axis=1)
            for i in np.argsort(d, kind="stable"):
                c = self._candidates[int(i)]
                if c not in used or len(used) >= len(self._candidates):
                    out.append(c)
                    used.add(c)
                    break
        return out


@register_strategy
class VantageStrategy(Strategy):
    """Initial design, then GP + batch q-UCB with pending views (the paper's Algorithm 1)."""

    name = "vantage"
    surrogate = True
    tables = ("table1", "table2")
    table_order = 99
    colour = "tab:red"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        cfg = self.config
        views: list[Viewpoint] = []
        start = self.n_suggested
        if start < cfg.n_init:
            take = min(q, cfg.n_init - start)
            views += self._design(start, take)
        remaining = q - len(views)
        if remaining == 0:
            return views
        if len(self.observations) < 2:
            # Nothing to fit a GP to yet: keep extending the space-filling design.
            return views + self._design(start + len(views), remaining)
        return views + self._bo_batch(remaining, seed, extra_pending=views)

    #: views that replace the initial design, in order (a set strategy's stage that begins where
    #: the stage before found value); None, or fewer than a design asks for: the configured design
    initial_views: list[Viewpoint] | None = None

    def _design(self, start: int, n: int) -> list[Viewpoint]:
        if self.initial_views is not None:
            given = self.initial_views[start : start + n]
            if len(given) == n:
                return given
        nu = design_points(self.config.init, start + n, self.config.seed)[start:]
        return self._snap(unit_to_views(nu))

    def fit_model(self, seed: int = 0):
        """The surrogate (``config.model``) on the current observations (None with fewer than two)."""
        if len(self.observations) < 2:
            return None
        with torch_threads(self.config.torch_threads):
            return fit_surrogate(self.observations, self.config.model, self.config.gp, seed=seed)

    def _bo_batch(self, q: int, seed: int, extra_pending: Sequence[Viewpoint]) -> list[Viewpoint]:
        model = self.fit_model(seed)
        pending = list(self.pending) + list(extra_pending)
        X_pending = views_to_unit(pending) if pending else None
        candidates = None
        if self._candidates is not None:
            candidates = views_to_unit(self._unused_candidates(extra_pending))
        X_observed = views_to_unit([o.view for o in self.observations])
        if self.config.model == "composite":
            # the composite posterior is read on a finite set: the candidates, else a 5° grid over Θ
            candidates = composite_domain() if candidates is None else candidates
            extra = [X_observed] + ([X_pending] if X_pending is not None else [])
            model.cache(torch.cat([candidates, *extra]))
        X, value = optimize_qucb(
            model, q, self.config.acquisition, seed, X_pending=X_pending, candidates=candidates, X_baseline=X_observed
        )
        self.last_fit = posterior_snapshot(model, len(self.observations), value)
        return unit_to_views(X.numpy())  # with candidates, X already is a subset of them


@register_strategy
class RandomStrategy(Strategy):
    """Seeded uniform random views: view k of the stream depends only on (seed, k)."""

    name = "random"
    tables = ("table1",)
    table_order = 2
    column = "standard"  # the paper's name for fine-tuning on random views
    colour = "tab:blue"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._random_views(self.n_suggested, q)


@register_strategy
class GridStrategy(Strategy):
    """A cell-centred grid of ``budget`` views in space-filling order (or the candidates in that order)."""

    name = "grid"
    needs_budget = True
    tables = ("table1",)
    table_order = 1
    colour = "tab:green"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        assert self.config.budget is not None
        grid = self._space_filling(self.config.budget)
        if self.n_suggested >= len(grid):
            raise VantageError(
                f"the grid's {len(grid)} views are all suggested: create a study with a larger --budget for more"
            )
        return grid[self.n_suggested : self.n_suggested + q]

    def exhausted(self) -> bool:
        assert self.config.budget is not None
        return self.n_suggested >= len(self._space_filling(self.config.budget))


@register_strategy
class DefaultStrategy(Strategy):
    """The base policy π0 at its own view: one evaluation of the default view, then nothing."""

    name = "default"
    single_round = True

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return [DEFAULT_VIEW] if self.n_suggested == 0 else []

    def exhausted(self) -> bool:
        return self.n_suggested > 0


@register_strategy
class VRStrategy(Strategy):
    """Viewpoint randomization: each ask is one fine-tune on ``vr_views`` random views at once (q is ignored)."""

    name = "vr"
    grouped = True
    single_round = True
    tables = ("table2",)
    table_order = 10
    colour = "tab:purple"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._random_views(self.n_suggested, self.config.vr_views)


@register_strategy
class GridSetStrategy(Strategy):
    """Grid-K: one fine-tune on ``vr_views`` space-filling views at once (the candidates, or Θ's cell-centred
    grid, in farthest-point order from the centre); VR-K's fair twin at equal views (q is ignored)."""

    name = "grid_set"
    grouped = True
    single_round = True
    tables = ("table2",)
    table_order = 11
    colour = "tab:olive"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._space_filling(self.config.vr_views)

    def exhausted(self) -> bool:
        return self.n_suggested > 0  # asked again, it would lay out the same views: the same fine-tune


@register_strategy
class VantageSetStrategy(Strategy):
    """K views for one fine-tune, chosen one stage at a time (greedy Bayesian optimization of a set).

    Stage k (k = 0 … K−1) gets ``stage_budget`` fine-tunes. Each scores a view θ by the success of π0
    fine-tuned on D0 ∪ D_S ∪ Dθ, S = {θ_1 … θ_k} the views the earlier stages chose; within the stage
    the search is ``vantage``'s (its own initial design of ``n_init`` views, then GP + q-UCB on that
    stage's results); with ``stage_start="previous"`` a stage after the first begins instead with
    the ``n_init`` best views of the stage before (a view that helped with S_{k−1} likely helps with
    S_k too, unless it is the one S just took), so its first fine-tunes go where value was found.
    When its results are all in, the stage's choice (``selection``: best observed, or the GP's)
    joins S. The result is the last stage's choice: one fine-tune on K views. A stage never overlaps
    the next (asking at a stage's end before its results are in gives no views), so S is fixed by
    the results alone and a reopened study rebuilds it exactly. Fine-tunes always start from π0,
    never from an earlier stage's fine-tune.
    """

    name = "vantage_set"
    surrogate = True
    builds_set = True
    tables = ("table2",)
    table_order = 90
    colour = "tab:orange"

    @property
    def total(self) -> int:
        """Fine-tunes over all stages."""
        assert self.config.stage_budget is not None
        return self.config.set_size * self.config.stage_budget

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        budget = self.config.stage_budget
        assert budget is not None
        if self.exhausted():
            return []
        if self.pending and self.n_suggested % budget == 0:
            return []  # the stage's last results are not in yet: its choice (and so S) is not known
        stage, chosen = self.stage()
        inner = self._stage_search(stage, chosen)
        views = inner._propose(min(q, (stage + 1) * budget - self.n_suggested), seed)
        self.last_fit, self.last_context = inner.last_fit, tuple(chosen)
        return views

    def stage(self) -> tuple[int, list[Viewpoint]]:
        """The stage the next suggestion belongs to and S, the views the finished stages chose."""
        assert self.config.stage_budget is not None
        current = min(self.n_suggested // self.config.stage_budget, self.config.set_size - 1)
        chosen: list[Viewpoint] = []
        for finished in range(current):
            results = self._results_with(chosen)
            if not results:
                raise VantageError(
                    f"stage {finished + 1} of {self.name} has no result (every fine-tune failed): nothing to choose"
                )
            chosen.append(results[self._choose(results)].view)
        return current, chosen

    def _results_with(self, chosen: Sequence[Viewpoint]) -> list[Observation]:
        return [o for o in self.observations if o.context == tuple(chosen)]

    def _best_of_stage(self, context: Sequence[Viewpoint], exclude: Sequence[Viewpoint]) -> list[Viewpoint]:
        """The views of the stage whose fine-tunes trained on ``context``, best observed rate first
        (ties: more trials, then earlier), less those in ``exclude``."""
        results = [o for o in self._results_with(context) if o.view not in set(exclude)]
        order = sorted(range(len(results)), key=lambda i: (-results[i].rate, -results[i].trials, i))
        return [results[i].view for i in order]

    def _choose(self, results: Sequence[Observation]) -> int:
        from vantage.optim.selection import choose

        pick = choose(results, self.config.selection, self.config.gp, self.config.model, seed=self.config.seed,
                      threads=self.config.torch_threads)  # fmt: skip
        assert pick is not None
        return pick.index

    def _stage_search(self, stage: int, chosen: Sequence[Viewpoint]) -> VantageStrategy:
        """``vantage`` on this stage's results alone, over the views not in S, seeded by the stage."""
        candidates = self.config.candidates
        if candidates is not None:
            taken = set(chosen)
            candidates = [c for c in candidates if Viewpoint(*c) not in taken] or candidates
        config = self.config.model_copy(
            update={"strategy": "vantage", "seed": derived_seed(self.config.seed, 2, stage), "candidates": candidates}
        )
        search = VantageStrategy(config)
        if stage > 0 and self.config.stage_start == "previous":
            search.initial_views = self._best_of_stage(chosen[:-1], exclude=chosen)[: self.config.n_init]
        assert self.config.stage_budget is not None
        search.restore(self._results_with(chosen), self.pending, self.n_suggested - stage * self.config.stage_budget)
        return search

    def fit_model(self, seed: int = 0):
        """The current stage's surrogate (None before it has two results)."""
        stage, chosen = self.stage()
        return self._stage_search(stage, chosen).fit_model(seed)

    def exhausted(self) -> bool:
        return self.n_suggested >= self.total

    def final_pool(self, observations: Sequence[Observation]) -> list[int]:
        """The results of the furthest stage reached: the fine-tunes on the most views."""
        if not observations:
            return []
        widest = max(len(o.context) for o in observations)
        return [i for i, o in enumerate(observations) if len(o.context) == widest]


@register_strategy
class VantageCoverStrategy(VantageSetStrategy):
    """K views for one fine-tune from a single search: the K single-view fine-tunes that cover the most together.

    The search is ``vantage_set``'s first stage (the same seeded views: in one run the two share
    those fine-tunes): ``stage_budget`` fine-tunes of D0 ∪ Dθ from π0, each told per objective view.
    When its results are all in, the set S is built greedily from their per-view results
    (:func:`~vantage.optim.coverage.greedy_cover`, rule ``coverage``): with ``model="composite"``
    from the composite GP's posterior mean of each cell, which pools the noisy few-rollout cells of
    neighbouring fine-tunes, else from the observed rates. The last ask is that set's fine-tune (its
    last view, with the others as context), and the final choice is that fine-tune. It costs
    ``stage_budget + 1`` fine-tunes where ``vantage_set`` spends K × ``stage_budget``: it predicts
    what a set does from what its members did alone instead of measuring each stage. With K = 1 it
    asks nothing after the search, and its choice is the search's.
    """

    name = "vantage_cover"
    set_stages = "one"
    final_round = True
    table_order = 91
    colour = "tab:brown"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        budget = self.config.stage_budget
        assert budget is not None
        if self.n_suggested < budget:
            return super()._propose(min(q, budget - self.n_suggested), seed)
        if self.exhausted() or self.pending:
            return []  # the set is asked once, after every search result is in
        chosen = self.covering_set()
        self.last_fit, self.last_context = None, tuple(chosen[:-1])
        return [chosen[-1]]

    def covering_set(self) -> list[Viewpoint]:
        """S: ``set_size`` of the searched views, chosen greedily by predicted coverage (best first)."""
        singles = self._results_with(())
        if len(singles) < self.config.set_size:
            raise VantageError(
                f"{self.name} has {len(singles)} results for a set of {self.config.set_size}: "
                "nothing to choose the set from (did its fine-tunes fail?)"
            )
        views, rates = per_view_rates(singles)
        if self.config.model == "composite":
            rates = self._smoothed(singles, views)
        return [singles[i].view for i in greedy_cover(rates, self.config.set_size, self.config.coverage)]

    def _smoothed(self, singles: Sequence[Observation], views: Sequence[Viewpoint]) -> np.ndarray:
        """The composite GP's posterior mean of every (θ_i, φ_j) cell, clipped to [0, 1]."""
        with torch_threads(self.config.torch_threads):
            model = fit_surrogate(singles, "composite", self.config.gp, seed=self.config.seed)
            cells = cell_features(views_to_unit([o.view for o in singles]), views_to_unit(list(views)))
            with torch.no_grad():
                mean = model.cells.posterior(cells).mean.reshape(len(singles), len(views))
        return mean.clamp(0.0, 1.0).numpy()

    def fit_model(self, seed: int = 0):
        """The search's surrogate on the single-view results (None before it has two)."""
        return self._stage_search(0, []).fit_model(seed)

    def exhausted(self) -> bool:
        assert self.config.stage_budget is not None
        return self.n_suggested >= self.config.stage_budget + (self.config.set_size > 1)


def make_strategy(config: StrategyConfig) -> Strategy:
    """The strategy object named by ``config.strategy``."""
    return strategy_class(config.strategy)(config)
