"""One view per fine-tune: the paper's method (``vantage``) and its baselines (``random``, ``grid``,
``default``), Sec. IV."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.optim.acquisition import optimize_qucb
from vantage.optim.composite import composite_domain
from vantage.optim.models import posterior_snapshot
from vantage.optim.space import design_points, unit_to_views, views_to_unit
from vantage.optim.strategies.base import Strategy
from vantage.optim.strategies.registry import register_strategy
from vantage.optim.surrogate import fit_surrogate
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint


@register_strategy
class VantageStrategy(Strategy):
    """Initial design, then GP + batch q-UCB with pending views (the paper's Algorithm 1)."""

    name = "vantage"
    surrogate = True
    tables = ("table1", "table2")
    table_order = 99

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

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._random_views(self.n_suggested, q)


@register_strategy
class GridStrategy(Strategy):
    """A cell-centred grid of ``budget`` views in space-filling order (or the candidates in that order)."""

    name = "grid"
    needs_budget = True
    tables = ("table1",)
    table_order = 1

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
