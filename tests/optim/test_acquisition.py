import math

import pytest
import torch

from vantage.optim.acquisition import AcquisitionConfig, make_qucb, optimize_qucb
from vantage.optim.models import GPConfig, fit_gp, posterior_mean_std

FAST = AcquisitionConfig(num_restarts=4, raw_samples=64, maxiter=100)


@pytest.fixture(scope="module")
def model():
    gen = torch.Generator().manual_seed(0)
    X = torch.rand(10, 2, generator=gen, dtype=torch.double)
    p = 0.2 + 0.6 * torch.exp(-((X - torch.tensor([0.7, 0.4])) ** 2).sum(-1) / 0.08)
    n = torch.full((10,), 50.0, dtype=torch.double)
    s = torch.binomial(n, p, generator=gen)
    return fit_gp(X, s, n, GPConfig())


def test_batch_is_in_the_unit_square_and_deterministic(model):
    X1, v1 = optimize_qucb(model, 4, FAST, seed=3)
    X2, v2 = optimize_qucb(model, 4, FAST, seed=3)
    assert X1.shape == (4, 2)
    assert torch.all((X1 >= 0) & (X1 <= 1))
    assert torch.equal(X1, X2) and v1 == v2


def test_q1_value_is_mean_plus_sqrt_beta_std(model):
    beta = 0.3
    x = torch.tensor([[0.4, 0.6]], dtype=torch.double)
    acq = make_qucb(model, beta, None, mc_samples=4096, seed=0)
    mu, sd = posterior_mean_std(model, x)
    assert acq(x.unsqueeze(0)).item() == pytest.approx((mu + math.sqrt(beta) * sd).item(), rel=2e-2)


def test_pending_views_push_the_next_batch_elsewhere(model):
    first, _ = optimize_qucb(model, 3, FAST, seed=1)
    second, _ = optimize_qucb(model, 3, FAST, seed=1, X_pending=first)
    dist = torch.cdist(second, first)
    assert dist.min().item() > 0.02


def test_finite_candidate_set(model):
    cands = torch.tensor([[0.1, 0.1], [0.5, 0.5], [0.7, 0.4], [0.9, 0.9], [0.3, 0.8]], dtype=torch.double)
    X, _ = optimize_qucb(model, 3, FAST, seed=0, candidates=cands)
    rows = {tuple(r) for r in X.tolist()}
    assert len(rows) == 3
    assert rows <= {tuple(r) for r in cands.tolist()}
    X_all, _ = optimize_qucb(model, 9, FAST, seed=0, candidates=cands)
    assert len(X_all) == len(cands)


def test_qlognei_batch_goes_where_improvement_is_likely(model):
    config = AcquisitionConfig(kind="qlognei", num_restarts=4, raw_samples=64, maxiter=100)
    X_observed = model.train_inputs[0]
    X1, v1 = optimize_qucb(model, 2, config, seed=2, X_baseline=X_observed)
    X2, _ = optimize_qucb(model, 2, config, seed=2, X_baseline=X_observed)
    assert torch.equal(X1, X2) and math.isfinite(v1)
    mu, _ = posterior_mean_std(model, X1)
    assert float(mu.max()) > 0.5  # near the landscape's peak at (0.7, 0.4), not in its 0.2 floor
    with pytest.raises(ValueError, match="X_baseline"):
        optimize_qucb(model, 2, config, seed=2)
