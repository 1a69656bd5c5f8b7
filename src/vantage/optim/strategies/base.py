"""The ask/tell interface every viewpoint-search strategy implements (:class:`Strategy`).

``ask(q)`` returns views to fine-tune on (and marks them pending); ``tell(view, successes,
trials)`` records the success of the policy fine-tuned on that view. A strategy's state is only
its observations, its pending views and how many views it has suggested, so a study store can
rebuild it exactly (:meth:`Strategy.restore`); every random choice is seeded by
``(config.seed, number of views suggested so far)``, so the same history gives the same asks.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar, Literal

import numpy as np
import torch

from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.optim.observations import Observation, ViewResult
from vantage.optim.selection import best_observed
from vantage.optim.space import (
    DEGREE_SCALE,
    dense_domain,
    derived_seed,
    design_points,
    farthest_point_order,
    round_view,
    space_filling_grid,
    unit_to_views,
    views_to_unit,
)
from vantage.optim.strategies.config import StrategyConfig
from vantage.viewpoints import Viewpoint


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
    * ``plans``: each suggestion is a whole plan of ``set_size`` views for one fine-tune: its view with
      the plan's other views as its context (:attr:`last_contexts`, one per suggestion), so a q-batch
      is q plans; its final choice is the best observed plan (a model of single views cannot rank them).
    * ``surrogate``: it fits a model of the landscape (:meth:`fit_model`); the stopping rules read
      it and each BO round stores a posterior snapshot for the report's maps.
    * ``tables``: which of the paper's tables compare it: ``"table1"`` (one view per fine-tune)
      and/or ``"table2"`` (viewpoint randomization against the method).
    * ``table_order``: its place among a table's columns (ascending; the method last).
    * ``column``: its column header in Table 1 (default: its name).

    How a strategy looks in the report's figures (its colour) is the report's business
    (:mod:`vantage.report.figures.common`).
    """

    name: ClassVar[str] = ""
    grouped: ClassVar[bool] = False
    single_round: ClassVar[bool] = False
    needs_budget: ClassVar[bool] = False
    builds_set: ClassVar[bool] = False
    plans: ClassVar[bool] = False
    set_stages: ClassVar[Literal["per_view", "one"]] = "per_view"
    final_round: ClassVar[bool] = False
    surrogate: ClassVar[bool] = False
    tables: ClassVar[tuple[str, ...]] = ()
    table_order: ClassVar[int] = 50
    column: ClassVar[str] = ""

    @classmethod
    def trains_on_several(cls) -> bool:
        """Whether its fine-tunes add several views at once (grouped, a set, or a plan): Table 2's columns."""
        return cls.grouped or cls.builds_set or cls.plans

    @classmethod
    def choice_rule(cls, rule: str) -> str:
        """The selection rule its final choice uses when ``rule`` is asked for: a model of single views
        cannot rank fine-tunes on several views together, so those keep the best observed."""
        return "best_observed" if cls.grouped or cls.plans else rule

    @classmethod
    def column_label(cls) -> str:
        """The strategy's column header in the paper's tables."""
        return cls.column or cls.name

    # ------------------------------------------------------------------ how a run drives it

    @classmethod
    def settings_from_study(cls, budget: int, views_per_finetune: int, set_size: int) -> dict[str, object]:
        """The :class:`StrategyConfig` keys this strategy takes from a run's budget: fine-tunes in all,
        views per grouped fine-tune and the set's size (a one-view search needs none of them)."""
        settings: dict[str, object] = {}
        if cls.needs_budget:
            settings["budget"] = budget
        if cls.grouped:
            settings["vr_views"] = views_per_finetune
        return settings

    @classmethod
    def rounds_in_run(cls, rounds: int, set_size: int) -> int:
        """Suggestion rounds a run asks of it: the initial design, then ``rounds`` rounds (once when it
        has nothing to search)."""
        return 1 if cls.single_round else 1 + rounds

    def __init__(self, config: StrategyConfig) -> None:
        self.config = config
        self.observations: list[Observation] = []
        self.pending: list[Viewpoint] = []
        self.n_suggested = 0
        self.last_fit: dict[str, object] | None = None  # GP snapshot of the last BO step, for plots
        #: the views the last ask's fine-tunes also train on (a set strategy's S; empty otherwise)
        self.last_context: tuple[Viewpoint, ...] = ()
        #: the last ask's context of each view, where they differ (a plan strategy's); None: last_context
        self.last_contexts: list[tuple[Viewpoint, ...]] | None = None
        self._asked_context: dict[Viewpoint, tuple[Viewpoint, ...]] = {}  # pending view -> its context
        self._candidates = [Viewpoint(h, v) for h, v in config.candidates] if config.candidates else None

    # ------------------------------------------------------------------ state

    def restore(self, observations: Sequence[Observation], pending: Sequence[Viewpoint], n_suggested: int,
                pending_contexts: Sequence[Sequence[Viewpoint]] | None = None) -> None:  # fmt: skip
        """Rebuild the state of a strategy from a study store's records (the pending views' contexts too)."""
        self.observations = list(observations)
        self.pending = list(pending)
        self.n_suggested = int(n_suggested)
        if pending_contexts is not None:
            self._asked_context = {round_view(v): tuple(c) for v, c in zip(pending, pending_contexts, strict=True)}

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
        self.last_contexts = None
        with torch_threads(self.config.torch_threads):
            views = [round_view(v) for v in self._propose(q, seed)]
        self.pending.extend(views)
        self.n_suggested += len(views)
        self._asked_context.update(zip(views, self.contexts_of_last_ask(len(views)), strict=True))
        return views

    def contexts_of_last_ask(self, n: int) -> list[tuple[Viewpoint, ...]]:
        """The context of each of the last ask's ``n`` views (what the store keeps with each suggestion)."""
        if self.last_contexts is None:
            return [self.last_context] * n
        return [tuple(round_view(c) for c in context) for context in self.last_contexts]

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
        obs = self.observations
        return obs[best_observed([o.rate for o in obs], [o.trials for o in obs])]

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
