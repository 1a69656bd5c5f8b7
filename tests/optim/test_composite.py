"""The composite surrogate: a GP on (θ, φ) cells whose mean over the objective views is the objective."""

from __future__ import annotations

import pytest
import torch

from vantage.errors import VantageError
from vantage.optim.composite import cell_features, composite_domain, fit_composite, per_view_matrix
from vantage.optim.models import GPConfig, posterior_mean_std, posterior_snapshot
from vantage.optim.observations import Observation, ViewResult
from vantage.optim.strategies import StrategyConfig, make_strategy
from vantage.optim.surrogate import fit_surrogate
from vantage.viewpoints import Viewpoint


def _cells(n_theta: int = 6, n_views: int = 5, seed: int = 0):
    """Per-view counts of a landscape where a fine-tune at θ helps the views near θ."""
    gen = torch.Generator().manual_seed(seed)
    theta = torch.rand(n_theta, 2, generator=gen, dtype=torch.double)
    views = torch.rand(n_views, 2, generator=gen, dtype=torch.double)
    p = 0.2 + 0.6 * torch.exp(-((theta[:, None] - views[None]) ** 2).sum(-1) / (2 * 0.2**2))
    trials = torch.full_like(p, 8.0)
    successes = torch.binomial(trials, p, generator=gen)
    return theta, views, successes, trials


@pytest.mark.parametrize("noise_deg", [0.0, 6.0])
def test_closed_form_equals_the_mean_of_the_cell_posterior(noise_deg):
    theta, views, s, n = _cells()
    model = fit_composite(theta, views, s, n, GPConfig(noise_deg=noise_deg))
    X = torch.tensor([[0.1, 0.9], [0.5, 0.5], [0.8, 0.2]], dtype=torch.double)
    post = model.posterior(X)
    with torch.no_grad():  # GPyTorch's own posterior over all q·M cells, averaged over the views
        cells = model.cells.posterior(cell_features(X, views))
        mean = cells.mean.reshape(3, len(views)).mean(-1)
        cov = cells.mvn.covariance_matrix.reshape(3, len(views), 3, len(views)).mean((1, 3))
    assert torch.allclose(post.mean.reshape(-1), mean, atol=1e-7)
    assert torch.allclose(post.mvn.covariance_matrix, cov, atol=1e-7)
    assert cov.diag().min() > 0


def test_cached_tables_and_marginals_equal_the_closed_form():
    theta, views, s, n = _cells()
    model = fit_composite(theta, views, s, n, GPConfig())
    grid = composite_domain(15.0)  # 13 × 7 views
    points = torch.cat([grid, theta[:2]])  # a grid and two views off it
    with torch.no_grad():
        mean, cov = model._joint(points.unsqueeze(0))
    model.cache(points)
    looked_up = model.posterior(points[[3, 40, len(points) - 1]])
    assert torch.allclose(looked_up.mean.reshape(-1), mean[0, [3, 40, len(points) - 1]], atol=1e-9)
    assert torch.allclose(looked_up.mvn.covariance_matrix, cov[0][[3, 40, -1]][:, [3, 40, -1]], atol=1e-8)
    mu, sd = posterior_mean_std(model, points)
    assert torch.allclose(mu, mean[0], atol=1e-9) and torch.allclose(sd, cov[0].diag().sqrt(), atol=1e-7)


def test_fitting_on_a_subset_of_cells_still_conditions_on_all():
    theta, views, s, n = _cells(n_theta=8, n_views=6)
    model = fit_composite(theta, views, s, n, GPConfig(fit_cells=20))
    assert model.fitted_hyperparameters()["cells"] == 48  # the posterior uses every cell
    again = fit_composite(theta, views, s, n, GPConfig(fit_cells=20))
    X = torch.rand(4, 2, dtype=torch.double, generator=torch.Generator().manual_seed(1))
    assert torch.equal(model.posterior(X).mean, again.posterior(X).mean)  # seeded subset: deterministic


def test_the_estimate_follows_well_measured_results():
    good, poor = Viewpoint(20, 10), Viewpoint(-80, -40)
    middle = Viewpoint(0, 0)
    obs = [_observation(good, [90, 85, 80]), _observation(poor, [10, 5, 0]), _observation(middle, [60, 40, 30])]
    model = fit_surrogate(obs, "composite", GPConfig())
    mu, sd = posterior_mean_std(model, torch.tensor([good.to_unit(), poor.to_unit()], dtype=torch.double))
    assert abs(float(mu[0]) - 0.85) < 0.08 and abs(float(mu[1]) - 0.05) < 0.08
    assert float(sd.max()) < 0.1
    snap = posterior_snapshot(model, len(obs), None)
    assert snap["hyperparameters"]["model"] == "composite" and len(snap["mean"]) == 190
    reach = snap["hyperparameters"]["reach_deg"]
    assert reach == [
        snap["hyperparameters"]["offset_lengthscale"][2] * 180,
        snap["hyperparameters"]["offset_lengthscale"][3] * 90,
    ]


def _observation(view: Viewpoint, percent: list[int], trials: int = 100) -> Observation:
    views = [Viewpoint(0, 0), Viewpoint(30, 15), Viewpoint(-45, 0)]
    per_view = tuple(ViewResult(v, p * trials // 100, trials) for v, p in zip(views, percent, strict=True))
    return Observation(view, sum(r.successes for r in per_view), trials * len(views), per_view)


def test_composite_strategy_asks_distinct_views_deterministically():
    config = StrategyConfig(model="composite", n_init=3, q=3, seed=4)
    asked = []
    for _ in range(2):
        strat = make_strategy(config)
        for view in strat.ask():
            strat.tell(view, *_told(view))
        asked.append(strat.ask())
    assert asked[0] == asked[1] and len(set(asked[0])) == 3
    assert strat.last_fit is not None and strat.last_fit["hyperparameters"]["model"] == "composite"


def _told(view: Viewpoint) -> tuple[int, int, tuple[ViewResult, ...]]:
    near = 4 if abs(view.h) < 40 else 1
    per_view = (ViewResult(Viewpoint(0, 0), near, 4), ViewResult(Viewpoint(45, 0), 2, 4))
    return sum(r.successes for r in per_view), 8, per_view


def test_composite_model_refuses_results_without_per_view_counts():
    obs = [_observation(Viewpoint(0, 0), [50, 50, 50]), Observation(Viewpoint(10, 0), 3, 4)]
    with pytest.raises(VantageError, match="needs per-view results, and view 10"):
        fit_surrogate(obs, "composite", GPConfig())
    strat = make_strategy(StrategyConfig(model="composite"))
    with pytest.raises(VantageError, match="do not add up"):
        strat.tell(Viewpoint(0, 0), 5, 8, (ViewResult(Viewpoint(0, 0), 1, 4), ViewResult(Viewpoint(9, 0), 1, 4)))


def test_per_view_rows_must_name_the_same_views():
    with pytest.raises(ValueError, match="other views than the first"):
        per_view_matrix([[((0, 0), 1, 2), ((5, 0), 1, 2)], [((0, 0), 1, 2), ((6, 0), 1, 2)]])
