"""Several views in one fine-tune, chosen by search: ``vantage_set`` (greedy, a stage per view of the set)
and ``vantage_cover`` (one search of single views, then the set that covers the objective's views best)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.optim.composite import cell_features
from vantage.optim.coverage import greedy_cover, per_view_rates
from vantage.optim.observations import Observation
from vantage.optim.selection import choose, observed_order
from vantage.optim.space import derived_seed, views_to_unit
from vantage.optim.strategies.base import Strategy
from vantage.optim.strategies.registry import register_strategy
from vantage.optim.strategies.single_view import VantageStrategy
from vantage.optim.surrogate import fit_surrogate
from vantage.viewpoints import Viewpoint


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

    @classmethod
    def settings_from_study(cls, budget: int, views_per_finetune: int, set_size: int) -> dict[str, object]:
        """Its K, and for every stage the budget a one-view strategy gets in all."""
        return {**super().settings_from_study(budget, views_per_finetune, set_size), "set_size": set_size,
                "stage_budget": budget}  # fmt: skip

    @classmethod
    def rounds_in_run(cls, rounds: int, set_size: int) -> int:
        """The search's rounds once per stage (one stage per view of the set, or one), and for a strategy
        that fine-tunes its chosen set at the end, one round more."""
        stages = set_size if cls.set_stages == "per_view" else 1
        return stages * (1 + rounds) + int(cls.final_round)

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
        order = observed_order([o.rate for o in results], [o.trials for o in results])
        return [results[i].view for i in order]

    def _choose(self, results: Sequence[Observation]) -> int:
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
