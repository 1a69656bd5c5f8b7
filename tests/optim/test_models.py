import pytest
import torch
from pydantic import ValidationError

from vantage.optim.kernels import InputNoiseRBFKernel
from vantage.optim.models import GPConfig, binomial_yvar, fit_gp, hyperparameters, posterior_mean_std


def _data(seed=0, n=12):
    gen = torch.Generator().manual_seed(seed)
    X = torch.rand(n, 2, generator=gen, dtype=torch.double)
    p = 0.2 + 0.6 * torch.exp(-((X - 0.6) ** 2).sum(-1) / 0.1)
    trials = torch.full((n,), 50.0, dtype=torch.double)
    s = torch.binomial(trials, p, generator=gen)
    return X, s, trials


def test_binomial_variance_with_jeffreys_estimate_and_floor():
    s = torch.tensor([0.0, 25.0, 50.0], dtype=torch.double)
    n = torch.tensor([50.0, 50.0, 50.0], dtype=torch.double)
    var = binomial_yvar(s, n, floor=1e-6)
    assert var[1].item() == pytest.approx(0.5 * 0.5 / 50.0, rel=1e-3)
    assert var[0].item() > 0 and var[0].item() == pytest.approx(var[2].item())
    assert binomial_yvar(s, n * 1e6, floor=1e-4).min().item() == pytest.approx(1e-4)


def test_binomial_noise_trusts_observations_with_more_trials():
    X = torch.tensor([[0.2, 0.5], [0.8, 0.5], [0.5, 0.2]], dtype=torch.double)
    s = torch.tensor([5.0, 500.0, 20.0], dtype=torch.double)
    n = torch.tensor([10.0, 1000.0, 40.0], dtype=torch.double)
    model = fit_gp(X, s, n, GPConfig(noise="binomial"))
    _, sd = posterior_mean_std(model, X[:2])
    assert sd[1] < 0.5 * sd[0]


def test_shared_scenes_give_the_gp_the_noise_of_their_scenes_not_their_rollouts():
    """26 views × 4 shared scenes: an observation of 104 rollouts is 4 draws, and the GP's fixed noise
    is that of 4 (fit_surrogate passes them), not of 104."""
    from vantage.optim.observations import Observation, ViewResult
    from vantage.optim.surrogate import fit_surrogate
    from vantage.viewpoints import Viewpoint

    views = [Viewpoint(h, 0) for h in range(-90, 91, 30)]
    observations = [
        Observation(v, 13 * k % 50 + 10, 104, tuple(ViewResult(Viewpoint(h, 0), 2, 4) for h in range(26)))
        for k, v in enumerate(views)
    ]
    per_view = fit_surrogate(observations, "scalar", GPConfig())
    shared = fit_surrogate(observations, "scalar", GPConfig(scenes="shared"))
    noise = {name: m.likelihood.noise.detach().flatten() for name, m in (("per_view", per_view), ("shared", shared))}
    assert torch.allclose(noise["shared"], 26 * noise["per_view"], rtol=1e-6)  # Standardize scales both alike


def test_learned_noise_option_fits_one_noise_level():
    X, s, n = _data()
    model = fit_gp(X, s, n, GPConfig(noise="learned"))
    hp = hyperparameters(model)
    assert "noise" in hp and hp["noise"] > 0
    assert len(hp["lengthscale"]) == 2


def test_fit_is_deterministic_and_tracks_the_data():
    X, s, n = _data(seed=1, n=20)
    a = hyperparameters(fit_gp(X, s, n, GPConfig()))
    b = hyperparameters(fit_gp(X, s, n, GPConfig()))
    assert a == b
    model = fit_gp(X, s, n, GPConfig())
    mu, _ = posterior_mean_std(model, X)
    assert torch.corrcoef(torch.stack([mu, s / n]))[0, 1] > 0.8


def test_input_noise_kernel_is_selected_by_noise_deg():
    X, s, n = _data()
    model = fit_gp(X, s, n, GPConfig(noise_deg=5.0))
    assert isinstance(model.covar_module.base_kernel, InputNoiseRBFKernel)
    assert hyperparameters(model)["sigma_x"] == pytest.approx([5 / 180, 5 / 90])


def test_config_rejects_unknown_keys_and_bad_values():
    with pytest.raises(ValidationError):
        GPConfig(noise_model="binomial")
    with pytest.raises(ValidationError):
        GPConfig(noise="poisson")
    with pytest.raises(ValidationError):
        GPConfig(yvar_floor=0)
