"""The surrogate of a success landscape, fitted to what a strategy observed: scalar or composite.

Strategies (:mod:`vantage.optim.strategies`) and selection rules (:mod:`vantage.optim.selection`) both
fit it; it lives here so that neither imports the other.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch

from vantage.errors import VantageError
from vantage.intervals import independent_draws
from vantage.optim.composite import fit_composite, per_view_matrix
from vantage.optim.models import GPConfig, fit_gp
from vantage.optim.observations import Observation
from vantage.optim.space import views_to_unit
from vantage.viewpoints import Viewpoint

SurrogateName = Literal["scalar", "composite"]
SelectionRule = Literal["best_observed", "posterior_mean", "posterior_lcb"]


def fit_surrogate(observations: Sequence[Observation], model: SurrogateName, gp: GPConfig, seed: int = 0):
    """The GP of the success landscape on ``observations``: scalar (one rate each) or composite (per view).

    The composite model needs every observation told per view, at the same objective views.
    """
    X = views_to_unit([o.view for o in observations])
    if model == "composite":
        missing = [o.view for o in observations if not o.per_view]
        if missing:
            raise VantageError(
                f"the composite model needs per-view results, and view {missing[0]} has none: "
                "observe with --from a file of per_view lists, or use --model scalar"
            )
        try:
            views, s, n = per_view_matrix([[(r.view.as_list(), r.successes, r.trials) for r in o.per_view]
                                           for o in observations])  # fmt: skip
        except ValueError as exc:
            raise VantageError(str(exc)) from None
        return fit_composite(X, views_to_unit([Viewpoint(h, v) for h, v in views]), s, n, gp, seed=seed)
    return fit_scalar(X, observations, gp, seed)


def fit_scalar(X: torch.Tensor, observations: Sequence[Observation], gp: GPConfig, seed: int = 0):
    """A GP of each observation's mean success at its inputs ``X`` (n × d: its view's ν, or a plan's
    features), with the binomial noise of the independent draws behind it."""
    s = torch.tensor([o.successes for o in observations], dtype=torch.double)
    n = torch.tensor([o.trials for o in observations], dtype=torch.double)
    draws = None
    if gp.scenes == "shared":  # K views of trials/K scenes: the scenes are the draws (vantage.intervals)
        draws = torch.tensor([independent_draws(o.trials, len(o.per_view) or 1, "shared") for o in observations],
                             dtype=torch.double)  # fmt: skip
    return fit_gp(X, s, n, gp, seed=seed, draws=draws)
