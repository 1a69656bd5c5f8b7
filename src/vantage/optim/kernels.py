"""Kernels on normalized viewpoints ν ∈ [0, 1]², including the input-noise SE kernel of Theorem 3.

Theorem 3 of the Vantage paper: if the camera is placed at x + ε with ε ~ N(0, σ_x² I) instead of
at x, the observed objective g(x) = E[f(x + ε)] of a GP f with squared-exponential kernel
k(x, x') = σ_f² exp(-‖x − x'‖² / 2ℓ²) is again a GP with the SE kernel

    k_g(x, x') = E[k(x + ε, x' + ε')] = σ_f² (ℓ² / ℓ_eff²)^{d/2} exp(-‖x − x'‖² / 2ℓ_eff²),
    ℓ_eff² = ℓ² + 2σ_x².

With ARD lengthscales ℓ_i and per-dimension placement noise σ_i the same Gaussian integral
factorizes over dimensions: ℓ_eff,i² = ℓ_i² + 2σ_i² and amplitude Π_i (ℓ_i² / ℓ_eff,i²)^{1/2}
(for equal ℓ_i and σ_i this is the theorem's (ℓ²/ℓ_eff²)^{d/2}).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from gpytorch.kernels import RBFKernel
from torch import Tensor

from vantage.viewpoints import H_RANGE, V_RANGE

#: Degrees spanned by each normalized coordinate: ν_h covers 180°, ν_v covers 90°.
SPAN_DEG: tuple[float, float] = (H_RANGE[1] - H_RANGE[0], V_RANGE[1] - V_RANGE[0])


def noise_deg_to_unit(noise_deg: float | Sequence[float]) -> Tensor:
    """Placement noise σ_x in degrees → standard deviation per normalized dimension.

    A scalar applies to both angles: σ_h = σ/180, σ_v = σ/90 (the same angular error is a
    larger step in ν_v because v spans half the range of h).
    """
    values = [float(noise_deg)] * 2 if isinstance(noise_deg, int | float) else [float(x) for x in noise_deg]
    if len(values) != 2 or any(not (x >= 0) for x in values):
        raise ValueError(f"noise_deg must be one or two non-negative numbers, got {noise_deg!r}")
    return torch.tensor([values[0] / SPAN_DEG[0], values[1] / SPAN_DEG[1]], dtype=torch.double)


class InputNoiseRBFKernel(RBFKernel):
    """SE (RBF, ARD) kernel averaged over Gaussian input noise (Theorem 3 of the Vantage paper).

    ``k(x, x') = Π_i (ℓ_i² / (ℓ_i² + 2σ_i²))^{1/2} · exp(-Σ_i (x_i − x'_i)² / 2(ℓ_i² + 2σ_i²))``

    The learnable lengthscale ℓ is that of the noise-free objective f; ``sigma_x`` (normalized
    units, one value per dimension, see :func:`noise_deg_to_unit`) is fixed. With σ_x = 0 this is
    exactly :class:`gpytorch.kernels.RBFKernel`. Wrap it in a ``ScaleKernel`` for σ_f².
    """

    has_lengthscale = True

    def __init__(self, sigma_x: Tensor | Sequence[float], **kwargs) -> None:
        super().__init__(**kwargs)
        sigma = torch.as_tensor(sigma_x, dtype=torch.double).reshape(-1)
        if torch.any(sigma < 0):
            raise ValueError("sigma_x must be non-negative")
        self.register_buffer("sigma_x", sigma)

    def effective_lengthscale(self) -> Tensor:
        """ℓ_eff = sqrt(ℓ² + 2σ_x²), same shape as ``self.lengthscale``."""
        ls = self.lengthscale
        return torch.sqrt(ls**2 + 2.0 * self.sigma_x.to(ls) ** 2)

    def amplitude(self) -> Tensor:
        """Π_i (ℓ_i² / ℓ_eff,i²)^{1/2}: the variance lost to averaging over placement noise."""
        ls = self.lengthscale
        ratio = ls**2 / self.effective_lengthscale() ** 2
        return torch.sqrt(ratio).prod(dim=-1, keepdim=True)  # (..., 1, 1)

    def forward(self, x1: Tensor, x2: Tensor, diag: bool = False, **params) -> Tensor:
        """k(x1, x2) of the input-noise SE kernel (``diag``: only the diagonal), as GPyTorch calls it."""
        ell = self.effective_lengthscale()
        x1_ = x1.div(ell)
        x2_ = x2.div(ell)
        dist2 = self.covar_dist(x1_, x2_, square_dist=True, diag=diag, **params)
        amp = self.amplitude()
        if diag:
            amp = amp.squeeze(-1)
        return amp * torch.exp(-0.5 * dist2)


def monte_carlo_input_noise_kernel(
    lengthscale: Tensor, sigma_x: Tensor, x1: Tensor, x2: Tensor, n_samples: int, seed: int
) -> Tensor:
    """Monte-Carlo estimate of E[k_SE(x1 + ε, x2 + ε')], ε, ε' ~ N(0, diag σ_x²) independent.

    Used by the tests to check :class:`InputNoiseRBFKernel` against the expectation it claims to be.
    """
    gen = torch.Generator().manual_seed(seed)
    eps1 = torch.randn((n_samples, *x1.shape), generator=gen, dtype=x1.dtype) * sigma_x
    eps2 = torch.randn((n_samples, *x2.shape), generator=gen, dtype=x2.dtype) * sigma_x
    a = (x1.unsqueeze(0) + eps1) / lengthscale  # (S, n1, d)
    b = (x2.unsqueeze(0) + eps2) / lengthscale  # (S, n2, d)
    d2 = ((a.unsqueeze(2) - b.unsqueeze(1)) ** 2).sum(-1)  # (S, n1, n2)
    return torch.exp(-0.5 * d2).mean(0)
