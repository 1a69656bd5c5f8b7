"""The final choice of a study: which of the observed views to deploy (its fine-tune is the selection).

``best_observed`` (the paper's rule) takes the view with the highest observed success rate s/n. With a
few dozen rollouts per view the observed rates are noisy, so it favours whichever view drew luckily.
``posterior_mean`` takes the observed view whose GP posterior mean of success is highest: the
surrogate weighs each rate by its binomial noise and pools it with the neighbouring views, so one
lucky draw counts for less. Both choose among views that were observed (only those have a
fine-tuned policy); with fewer than two observations ``posterior_mean`` falls back to
``best_observed`` and says so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import torch

from vantage.execution import torch_threads
from vantage.optim.models import GPConfig, fit_gp, posterior_mean_std
from vantage.optim.space import views_to_unit
from vantage.viewpoints import Viewpoint

SelectionRule = Literal["best_observed", "posterior_mean"]


@dataclass(frozen=True)
class Choice:
    """The chosen observation (its index in the list given), its estimated success and the rule used."""

    index: int
    estimate: float
    rule: SelectionRule


def best_observed(rates: Sequence[float], trials: Sequence[int]) -> int:
    """Index of the highest rate (ties: more trials, then the earlier one)."""
    return max(range(len(rates)), key=lambda i: (rates[i], trials[i], -i))


def choose(
    views: Sequence[Viewpoint],
    successes: Sequence[int],
    trials: Sequence[int],
    rule: SelectionRule,
    gp: GPConfig,
    seed: int = 0,
    threads: int | None = 1,
) -> Choice | None:
    """The observation to deploy under ``rule`` among views observed with successes out of trials.

    Args:
        views, successes, trials: the observations, one entry each (a view may repeat).
        rule: ``best_observed`` or ``posterior_mean`` (see the module docstring).
        gp: the surrogate's settings (the strategy's own), for ``posterior_mean``.
        seed: seeds the GP fit's restarts.
        threads: torch threads while fitting (None: leave torch's setting).

    Returns None without observations.
    """
    if not views:
        return None
    rates = [s / n for s, n in zip(successes, trials, strict=True)]
    if rule == "best_observed" or len(views) < 2:
        i = best_observed(rates, trials)
        return Choice(i, rates[i], "best_observed")
    X = views_to_unit(list(views))
    s = torch.tensor(list(successes), dtype=torch.double)
    n = torch.tensor(list(trials), dtype=torch.double)
    with torch_threads(threads):
        model = fit_gp(X, s, n, gp, seed=seed)
        mean, _ = posterior_mean_std(model, X)
    means = [float(m) for m in mean]
    i = best_observed(means, trials)  # the same tie-breaks, on the posterior means
    return Choice(i, means[i], "posterior_mean")
