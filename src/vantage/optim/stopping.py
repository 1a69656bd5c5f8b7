"""Stopping rules for a viewpoint search.

Two rules, checked after every completed round (a round is one ``ask`` whose views were all
observed or failed), and before them the budget: a strategy with a fixed one (a grid, a set
strategy's stages, a single round) that has suggested all of it and has no result pending is done
(rule ``budget``):

* ``no_improvement``: the best observed success rate has not improved by more than ε over the
  last ``patience`` completed rounds, b_R − b_{R−k} ≤ ε.
* ``ucb_below_lcb``: no view can still beat the best observed one by more than ε under the model,
  max_θ [μ(θ) + κσ(θ)] < max_{θ observed} [μ(θ) − κσ(θ)] + ε (the GP-UCB regret certificate of
  Srinivas et al., 2012, used as a stopping rule as in e.g. Makarova et al., 2022).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import torch
from pydantic import BaseModel, ConfigDict, Field

from vantage.optim.models import posterior_mean_std


class StoppingConfig(BaseModel):
    """Stopping settings (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    eps: float = Field(0.01, ge=0, description="improvement (success rate) that counts as progress")
    patience: int = Field(2, ge=1, description="completed rounds without progress before stopping")
    kappa: float = Field(2.0, gt=0, description="confidence multiplier κ of the UCB/LCB rule")


@dataclass
class StopState:
    """Outcome of the stopping rules: whether to stop, which rule fired, and the numbers behind it."""

    stop: bool
    rule: str | None
    completed_rounds: int
    best_by_round: list[float] = field(default_factory=list)
    max_ucb: float | None = None
    best_lcb: float | None = None
    message: str = ""

    def as_dict(self) -> dict[str, object]:
        """The state as a JSON-able dict (what ``vantage study status --json`` prints)."""
        return asdict(self)


def best_by_round(round_rates: Sequence[Sequence[float]]) -> list[float]:
    """Best observed rate after each completed round (cumulative max; rounds without data carry over)."""
    out: list[float] = []
    best = float("-inf")
    for rates in round_rates:
        if rates:
            best = max(best, max(rates))
        out.append(best)
    return out


def check_stopping(
    round_rates: Sequence[Sequence[float]],
    config: StoppingConfig,
    model=None,
    X_observed: torch.Tensor | None = None,
    X_domain: torch.Tensor | None = None,
) -> StopState:
    """Apply both rules; ``round_rates`` lists the observed rates of each *completed* round in order.

    The UCB/LCB rule needs a fitted ``model``, the normalized observed views and a set of views
    covering the domain (a dense grid or the finite candidate set); it is skipped without them.
    """
    bests = [b for b in best_by_round(round_rates) if b != float("-inf")]  # -inf only before the first data
    state = StopState(stop=False, rule=None, completed_rounds=len(round_rates), best_by_round=bests)
    if model is not None and X_observed is not None and X_domain is not None and len(X_observed):
        mu_d, sd_d = posterior_mean_std(model, X_domain)
        mu_o, sd_o = posterior_mean_std(model, X_observed)
        state.max_ucb = float((mu_d + config.kappa * sd_d).max())
        state.best_lcb = float((mu_o - config.kappa * sd_o).max())
        if state.max_ucb < state.best_lcb + config.eps:
            state.stop, state.rule = True, "ucb_below_lcb"
            state.message = (
                f"max UCB {state.max_ucb:.3f} < best LCB {state.best_lcb:.3f} + ε {config.eps:g}: "
                "no view is likely to beat the best one"
            )
            return state
    if len(bests) > config.patience:
        gain = bests[-1] - bests[-1 - config.patience]
        if gain <= config.eps:
            state.stop, state.rule = True, "no_improvement"
            state.message = (
                f"best success improved by {gain:.3f} ≤ ε {config.eps:g} over the last {config.patience} rounds"
            )
            return state
    state.message = "keep going"
    return state


class _Searcher(Protocol):
    """What :func:`strategy_stopping` reads of a strategy (``optim.strategies.Strategy`` has it)."""

    config: Any
    observations: Sequence[Any]
    pending: Sequence[Any]

    def fit_model(self, seed: int = 0):
        """The strategy's surrogate fitted with ``seed``, or None."""

    def search_domain(self) -> torch.Tensor:
        """ν of the views the strategy may suggest (n × 2)."""

    def exhausted(self) -> bool:
        """Whether the strategy has suggested all it ever will."""


def strategy_stopping(round_rates: Sequence[Sequence[float]], strategy: _Searcher) -> StopState:
    """Both rules for a strategy's search: the UCB/LCB rule reads the strategy's own surrogate.

    A strategy without one (``fit_model`` gives None) is judged by the no-improvement rule alone.
    The domain is the strategy's :meth:`search_domain` (its candidates, or a dense grid over Θ).
    """
    config = strategy.config.stopping
    if strategy.exhausted() and not strategy.pending:
        message = "the strategy has suggested its whole budget and every result is in: nothing left to ask"
        return StopState(True, "budget", len(round_rates), message=message)
    model = strategy.fit_model(seed=0)
    if model is None:
        return check_stopping(round_rates, config)
    observed = torch.tensor([o.view.to_unit() for o in strategy.observations], dtype=torch.double).reshape(-1, 2)
    return check_stopping(round_rates, config, model, observed, strategy.search_domain())
