import math

import pytest
import torch
from gpytorch.kernels import RBFKernel

from vantage.optim.kernels import InputNoiseRBFKernel, monte_carlo_input_noise_kernel, noise_deg_to_unit


def _kernel(lengthscale, sigma_x):
    k = InputNoiseRBFKernel(sigma_x=torch.tensor(sigma_x, dtype=torch.double), ard_num_dims=2).double()
    k.lengthscale = torch.tensor([lengthscale], dtype=torch.double)
    return k


def test_degrees_convert_per_dimension():
    sigma = noise_deg_to_unit(9.0)
    assert sigma.tolist() == pytest.approx([9.0 / 180.0, 9.0 / 90.0])
    assert noise_deg_to_unit([18.0, 4.5]).tolist() == pytest.approx([0.1, 0.05])
    with pytest.raises(ValueError):
        noise_deg_to_unit(-1.0)


def test_zero_noise_is_the_plain_se_kernel():
    x1 = torch.rand(5, 2, generator=torch.Generator().manual_seed(0), dtype=torch.double)
    x2 = torch.rand(4, 2, generator=torch.Generator().manual_seed(1), dtype=torch.double)
    k = _kernel([0.2, 0.4], [0.0, 0.0])
    ref = RBFKernel(ard_num_dims=2).double()
    ref.lengthscale = torch.tensor([[0.2, 0.4]], dtype=torch.double)
    assert torch.allclose(k(x1, x2).to_dense(), ref(x1, x2).to_dense(), atol=1e-12)


def test_matches_theorem_3_closed_form_isotropic():
    ell, sigma, d = 0.3, 0.1, 2
    k = _kernel([ell, ell], [sigma, sigma])
    x1 = torch.tensor([[0.2, 0.3]], dtype=torch.double)
    x2 = torch.tensor([[0.5, 0.7]], dtype=torch.double)
    ell_eff2 = ell**2 + 2 * sigma**2
    expected = (ell**2 / ell_eff2) ** (d / 2) * math.exp(-0.25 / (2 * ell_eff2))
    assert k(x1, x2).to_dense().item() == pytest.approx(expected, rel=1e-10)
    assert k.amplitude().item() == pytest.approx((ell**2 / ell_eff2) ** (d / 2))


def test_matches_monte_carlo_expectation_over_placement_noise():
    sigma = noise_deg_to_unit([12.0, 8.0])
    ls = torch.tensor([0.15, 0.25], dtype=torch.double)
    k = _kernel(ls.tolist(), sigma.tolist())
    gen = torch.Generator().manual_seed(3)
    x1 = torch.rand(6, 2, generator=gen, dtype=torch.double)
    x2 = torch.cat([x1[:2] + 0.03, torch.rand(4, 2, generator=gen, dtype=torch.double)])
    mc = monte_carlo_input_noise_kernel(ls, sigma, x1, x2, n_samples=100_000, seed=4)
    exact = k(x1, x2).to_dense().detach()
    # MC standard error is below 0.0016 for values in [0, 1] with 1e5 samples: 0.006 is ~4 SE.
    assert torch.max(torch.abs(mc - exact)).item() < 6e-3
    # And the noise matters: the plain SE kernel is far from the expectation.
    plain = _kernel(ls.tolist(), [0.0, 0.0])(x1, x2).to_dense().detach()
    assert torch.max(torch.abs(mc - plain)).item() > 0.05


def test_diag_agrees_with_full_matrix():
    k = _kernel([0.2, 0.3], [0.05, 0.02])
    x = torch.rand(5, 2, generator=torch.Generator().manual_seed(5), dtype=torch.double)
    full = k(x, x).to_dense().detach()
    diag = k(x, x, diag=True).detach()
    assert torch.allclose(torch.diagonal(full), diag, atol=1e-12)
