"""Whole collection plans, chosen by search: ``plan_search`` (Bayesian optimization over a plan family)."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import torch

from vantage.errors import VantageError
from vantage.optim.acquisition import optimize_qucb
from vantage.optim.plan_family import parameter_points, plan_features, plan_key, plan_views
from vantage.optim.space import derived_seed, round_view
from vantage.optim.strategies.base import Strategy
from vantage.optim.strategies.config import StrategyConfig
from vantage.optim.strategies.registry import register_strategy
from vantage.optim.surrogate import fit_scalar
from vantage.viewpoints import Viewpoint

#: plans the acquisition chooses among: a seeded Sobol set over the family's parameters (fewer once
#: snapping to a candidate set makes some of them the same plan)
ACQUISITION_POOL = 512
#: the design's plans: the first unused plans along a seeded Sobol sequence of this length
DESIGN_POOL = 256

Plan = tuple[Viewpoint, ...]


@register_strategy
class PlanSearchStrategy(Strategy):
    """K views for one fine-tune per suggestion, searched over a ring family by GP + q-UCB on plan features.

    Every suggestion is a whole plan (:mod:`vantage.optim.plan_family`): K views on a ring of some
    centre and spread, snapped to the candidates when there are any; one fine-tune of π0 on D0 and the
    plan's K views. The first ``n_init`` plans are the first distinct ones along a seeded Sobol
    sequence of the family's parameters; after that, a GP (binomial noise, the toolkit's SE kernel)
    on the observed plans' features (centroid and spread of their views) and q-UCB with the pending
    plans as ``X_pending``, chosen greedily one plan at a time from a seeded pool of the family's
    plans that have not been tried. The final choice is the best observed plan (the fine-tune it
    already is). It costs a search's fine-tunes, each on K views, where ``vr`` spends one; it asks
    whether searching the plan family finds more than a random plan, where searching single mounts
    found nothing random choice did not. Placement noise (``noise_deg``) is not modelled here: a
    plan's features move little when each of its cameras does.

    In a study store a plan is a suggestion's view with the plan's other views as its context (the
    fine-tune's views are ``context + view``), so ask/tell for a rig is that of any set.
    """

    name = "plan_search"
    plans = True
    tables = ("table2",)
    table_order = 92
    column = "plan search"

    @classmethod
    def settings_from_study(cls, budget: int, views_per_finetune: int, set_size: int) -> dict[str, object]:
        """Its K: the views of every plan."""
        return {**super().settings_from_study(budget, views_per_finetune, set_size), "set_size": set_size}

    def __init__(self, config: StrategyConfig) -> None:
        super().__init__(config)
        if self._candidates is not None and len(self._candidates) < config.set_size:
            raise VantageError(
                f"{self.name}: a plan of {config.set_size} views needs as many candidates, and there are "
                f"{len(self._candidates)}: give more candidates or a smaller set_size"
            )

    # ------------------------------------------------------------------ plans seen so far

    def observed_plans(self) -> list[Plan]:
        """The views of every observed fine-tune, in the order they were told."""
        return [(*o.context, o.view) for o in self.observations]

    def pending_plans(self) -> list[Plan]:
        """The views of every plan asked and not told yet."""
        return [(*self._asked_context.get(v, ()), v) for v in self.pending]

    @functools.cached_property
    def design_plans(self) -> list[Plan]:
        """The distinct plans along the seeded design sequence (a function of the config alone)."""
        return self._plans_of(parameter_points(DESIGN_POOL, self.config.seed))

    @functools.cached_property
    def acquisition_pool(self) -> list[Plan]:
        """The distinct plans the acquisition chooses among (a function of the config alone)."""
        return self._plans_of(parameter_points(ACQUISITION_POOL, derived_seed(self.config.seed, 3)))

    def _plans_of(self, points: np.ndarray) -> list[Plan]:
        """The distinct plans of parameter points, in order."""
        candidates = self._candidates or None
        seen: set[frozenset[Viewpoint]] = set()
        plans = []
        for x in points:
            plan = plan_views(x, self.config.set_size, candidates)
            if plan_key(plan) not in seen:
                seen.add(plan_key(plan))
                plans.append(plan)
        return plans

    def _untried(self, plans: Sequence[Plan], also: Sequence[Plan] = ()) -> list[Plan]:
        used = {plan_key(p) for p in [*self.observed_plans(), *self.pending_plans(), *also]}
        return [p for p in plans if plan_key(p) not in used]

    # ------------------------------------------------------------------ asking

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        chosen: list[Plan] = []
        if self.n_suggested < self.config.n_init:
            chosen = self._untried(self.design_plans)[: min(q, self.config.n_init - self.n_suggested)]
        if len(chosen) < q:
            if len(self.observations) < 2:  # nothing to fit a GP to yet: go on along the design
                chosen += self._untried(self.design_plans, chosen)[: q - len(chosen)]
            else:
                chosen += self._bo_plans(q - len(chosen), seed, chosen)
        return self._as_suggestions(chosen)

    def _bo_plans(self, q: int, seed: int, extra_pending: Sequence[Plan]) -> list[Plan]:
        """``q`` plans by q-UCB, one at a time, each joining the pending plans of the next."""
        gp = self.config.gp.model_copy(update={"noise_deg": 0.0})
        features = _features_of(self.observed_plans())
        model = fit_scalar(features, self.observations, gp, seed=seed)
        pending = [*self.pending_plans(), *extra_pending]
        chosen: list[Plan] = []
        for step in range(q):
            left = self._untried(self.acquisition_pool, [*extra_pending, *chosen])
            if not left:
                break
            choices = _features_of(left)
            X, _ = optimize_qucb(model, 1, self.config.acquisition, derived_seed(seed, step),
                                 X_pending=_features_of([*pending, *chosen]), candidates=choices,
                                 X_baseline=features)  # fmt: skip
            chosen.append(left[_row_of(choices, X[0])])
        return chosen

    def _as_suggestions(self, plans: Sequence[Plan]) -> list[Viewpoint]:
        """Each plan as one suggestion: a view no other pending plan is told by, with the rest as its context."""
        taken = set(self.pending)
        views, contexts = [], []
        for plan in plans:
            ordered = sorted((round_view(v) for v in plan), key=lambda v: (v.h, v.v))
            own = next((v for v in ordered if v not in taken), None)
            if own is None:  # every view of the plan tells another pending plan: it waits for a later ask
                continue
            taken.add(own)
            views.append(own)
            contexts.append(tuple(v for v in ordered if v != own))
        self.last_context, self.last_contexts = (), contexts
        return views

    def fit_model(self, seed: int = 0):
        """None: its GP is over plans, not single views (the stopping rules judge it by no improvement)."""
        return None


def _features_of(plans: Sequence[Plan]) -> torch.Tensor | None:
    if not plans:
        return None
    return torch.tensor(np.array([plan_features(p) for p in plans]), dtype=torch.double)


def _row_of(rows: torch.Tensor, x: torch.Tensor) -> int:
    """The index of the row of ``rows`` nearest ``x`` (the acquisition returns one of them, clamped)."""
    return int(torch.argmin((rows - x).abs().sum(-1)))
