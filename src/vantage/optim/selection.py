"""The final choice of a study: which of the observed views to deploy (its fine-tune is the selection).

``best_observed`` (the paper's rule) takes the view with the highest observed success rate s/n. With a
few dozen rollouts per view the observed rates are noisy, so it favours whichever view drew luckily.
``posterior_mean`` takes the observed view whose GP posterior mean of success is highest: the
surrogate weighs each rate by its binomial noise and pools it with the neighbouring views, so one
lucky draw counts for less. ``posterior_lcb`` takes the highest lower confidence bound μ − σ of the
posterior instead, which also prefers views the model is sure of. All choose among views that were
observed (only those have a fine-tuned policy); with fewer than two observations the model rules
fall back to ``best_observed`` and say so. The estimate reported is the posterior mean either way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from vantage.execution import torch_threads
from vantage.optim.models import GPConfig, posterior_mean_std
from vantage.optim.observations import Observation
from vantage.optim.space import views_to_unit
from vantage.optim.surrogate import SelectionRule, SurrogateName, fit_surrogate


@dataclass(frozen=True)
class Choice:
    """The chosen observation (its index in the list given), its estimated success and the rule used."""

    index: int
    estimate: float
    rule: SelectionRule


def observed_order(rates: Sequence[float], trials: Sequence[int]) -> list[int]:
    """Indices from the best observed rate to the worst: the one tie-break of every "best observed"
    (a higher rate first; on a tie, more trials, then the earlier one)."""
    return sorted(range(len(rates)), key=lambda i: (-rates[i], -trials[i], i))


def best_observed(rates: Sequence[float], trials: Sequence[int]) -> int:
    """Index of the highest rate (ties: more trials, then the earlier one; :func:`observed_order`)."""
    return observed_order(rates, trials)[0]


def choose(
    observations: Sequence[Observation],
    rule: SelectionRule,
    gp: GPConfig,
    model: SurrogateName = "scalar",
    seed: int = 0,
    threads: int | None = 1,
    fitted=None,
) -> Choice | None:
    """The observation to deploy under ``rule`` (its index in ``observations``; a view may repeat).

    Args:
        observations: what was observed (successes out of trials, per view for the composite model).
        rule: ``best_observed``, ``posterior_mean`` or ``posterior_lcb`` (see the module docstring).
        gp, model: the surrogate's settings and kind (the strategy's own), for the model rules.
        seed: seeds the GP fit's restarts.
        threads: torch threads while fitting (None: leave torch's setting).
        fitted: that surrogate already fitted to ``observations`` (it is fitted here otherwise).

    Returns None without observations.
    """
    if not observations:
        return None
    rates = [o.rate for o in observations]
    trials = [o.trials for o in observations]
    if rule == "best_observed" or len(observations) < 2:
        i = best_observed(rates, trials)
        return Choice(i, rates[i], "best_observed")
    X = views_to_unit([o.view for o in observations])
    with torch_threads(threads):
        fitted = fit_surrogate(observations, model, gp, seed=seed) if fitted is None else fitted
        mean, std = posterior_mean_std(fitted, X)
    score = mean - std if rule == "posterior_lcb" else mean
    i = best_observed([float(x) for x in score], trials)  # the same tie-breaks, on the model's scores
    return Choice(i, float(mean[i]), rule)
