"""The composite surrogate: a GP over (θ, φ) cells whose mean over the objective views is the objective.

A candidate θ is evaluated at M objective views φ_1 … φ_M, so one fine-tune gives M binomial counts
s_j / n_j, and the objective is their mean J(θ) = (1/M) Σ_j f(θ, φ_j). The scalar model
(:mod:`~vantage.optim.models`) sees only that mean; this one models f itself, as in Bayesian
optimization of composite functions (Astudillo & Frazier, 2019, ICML), and reads J off it exactly:
J is linear in f, so under a GP on f it is again Gaussian,

    E[J(θ)] = μ + a(θ)ᵀ (K + D)⁻¹ (y − μ),        a(θ)_c = (1/M) Σ_j k((θ, φ_j), x_c),
    Cov[J(θ), J(θ')] = (1/M²) Σ_{j,l} k((θ, φ_j), (θ', φ_l)) − a(θ)ᵀ (K + D)⁻¹ a(θ'),

with x_c the observed cells, K their covariance and D their binomial noise (as in the scalar model,
Var[s/n] = p̃(1 − p̃)/n per cell). Averaging the cross-covariance over the views *before* the solve
keeps a q-batch's cost at q columns rather than q·M.

**Kernel.** A cell (θ, φ) is given to the kernel as (φ, θ − φ, θ): where it is seen from, how far
that is from where the fine-tune's data were shot, and where that was. The kernel is the sum of

* an SE kernel on φ alone: the success at view φ that does not depend on the fine-tune (what the
  base policy already does there),
* an SE-ARD kernel on (φ, θ − φ): the part a fine-tune at θ adds (or takes) at φ, which falls off
  with the distance θ − φ at its own learned rate, and
* an SE-ARD kernel on θ alone: what a fine-tune's data do at every view alike (all the scalar
  model sees).

A fine-tune helping the views near its own is then one lengthscale, learned from every cell, rather
than something each candidate's mean has to show on its own. With placement noise (``noise_deg``),
the θ − φ and θ dimensions use the input-noise SE kernel of Theorem 3 (the camera error moves θ).

Hyperparameters are fitted by maximizing the marginal likelihood (``fit_gpytorch_mll``) on at most
``fit_cells`` cells (a seeded subset when there are more: the fit is cubic in the cells, 40 trials
× 67 views are 2680), with at most ``fit_iterations`` L-BFGS-B steps, and the posterior then
conditions on all of them.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import torch
from botorch.fit import fit_gpytorch_mll
from botorch.models import SingleTaskGP
from botorch.models.model import Model
from botorch.models.transforms.outcome import Standardize
from botorch.models.utils.gpytorch_modules import get_covar_module_with_dim_scaled_prior
from botorch.posteriors.gpytorch import GPyTorchPosterior
from gpytorch.constraints import GreaterThan
from gpytorch.distributions import MultivariateNormal
from gpytorch.kernels import AdditiveKernel, Kernel, ScaleKernel
from gpytorch.mlls import ExactMarginalLogLikelihood
from gpytorch.priors import GammaPrior, LogNormalPrior
from torch import Tensor

from vantage.optim.kernels import SPAN_DEG, InputNoiseRBFKernel, noise_deg_to_unit
from vantage.optim.models import DTYPE, GPConfig, binomial_yvar

#: Feature layout of one cell: (φ_h, φ_v, θ_h − φ_h, θ_v − φ_v, θ_h, θ_v), all in normalized units.
VIEW_DIMS = (0, 1)
OFFSET_DIMS = (0, 1, 2, 3)
THETA_DIMS = (4, 5)
N_FEATURES = 6


def composite_domain(step_deg: float = 5.0) -> Tensor:
    """ν of a grid over Θ with ``step_deg`` spacing in both angles (37 × 19 views at 5°), where the
    composite model's acquisition looks when the study has no candidate set."""
    n_h, n_v = round(180.0 / step_deg) + 1, round(90.0 / step_deg) + 1
    return torch.cartesian_prod(torch.linspace(0, 1, n_h, dtype=DTYPE), torch.linspace(0, 1, n_v, dtype=DTYPE))


def cell_features(theta: Tensor, views: Tensor) -> Tensor:
    """Features (φ, θ − φ, θ) of every (θ_i, φ_j): ``theta`` (… × q × 2), ``views`` (M × 2) → (… × q·M × 6)."""
    q = theta.shape[-2]
    m = views.shape[0]
    th = theta.unsqueeze(-2).expand(*theta.shape[:-1], m, 2)  # … × q × M × 2
    ph = views.to(theta).expand_as(th)
    return torch.cat([ph, th - ph, th], dim=-1).reshape(*theta.shape[:-2], q * m, N_FEATURES)


def _se_part(dims: tuple[int, ...], noise_deg: float, noisy: tuple[int, ...]) -> Kernel:
    """SE-ARD on ``dims`` with BoTorch's dimension-scaled prior; placement noise on the ``noisy`` ones (Theorem 3)."""
    if noise_deg <= 0 or not noisy:
        return get_covar_module_with_dim_scaled_prior(ard_num_dims=len(dims), active_dims=dims)
    prior = LogNormalPrior(loc=math.sqrt(2) + 0.5 * math.log(len(dims)), scale=math.sqrt(3))
    sigma = torch.zeros(len(dims), dtype=DTYPE)
    sigma[list(noisy)] = noise_deg_to_unit(noise_deg)
    return InputNoiseRBFKernel(
        sigma_x=sigma,
        ard_num_dims=len(dims),
        active_dims=dims,
        lengthscale_prior=prior,
        lengthscale_constraint=GreaterThan(2.5e-2, transform=None, initial_value=prior.mode),
    )


def make_cell_kernel(config: GPConfig) -> Kernel:
    """σ_a² SE(φ) + σ_b² SE-ARD(φ, θ − φ) + σ_c² SE-ARD(θ), with placement noise on θ − φ and θ."""
    parts = (
        _se_part(VIEW_DIMS, config.noise_deg, ()),
        _se_part(OFFSET_DIMS, config.noise_deg, (2, 3)),
        _se_part(THETA_DIMS, config.noise_deg, (0, 1)),
    )
    return AdditiveKernel(*(ScaleKernel(part, outputscale_prior=GammaPrior(2.0, 0.15)) for part in parts))


def _cell_gp(X: Tensor, Y: Tensor, Yvar: Tensor, config: GPConfig) -> SingleTaskGP:
    kernel = make_cell_kernel(config)
    return SingleTaskGP(X, Y, train_Yvar=Yvar, covar_module=kernel, outcome_transform=Standardize(m=1))


class ViewMeanGP(Model):
    """The posterior of J(θ) = mean over the objective views of a GP fitted to (θ, φ) cells.

    A BoTorch ``Model`` with one output over normalized θ (… × q × 2), so q-UCB, the pending views
    and ``optimize_acqf_discrete`` use it as they use the scalar GP. The J-posterior is computed from
    the fitted kernel's hyperparameters in closed form (module docstring); :meth:`cache` stores it
    jointly on a finite set of views so that an acquisition over that set only looks numbers up.
    """

    _num_outputs = 1

    def __init__(self, cells: SingleTaskGP, views: Tensor) -> None:
        super().__init__()
        self.cells = cells
        self.views = views
        view_part, offset_part, theta_part = cells.covar_module.kernels
        with torch.no_grad():
            self._sa2, self._la = _scale_and_lengthscale(view_part)
            self._sb2, self._lb = _scale_and_lengthscale(offset_part)
            self._sc2, self._lc = _scale_and_lengthscale(theta_part)
            train = cells.train_inputs[0]
            self._train_view, self._train_offset, self._train_theta = train[:, :2], train[:, 2:4], train[:, 4:]
            noise = cells.likelihood.noise_covar.noise.reshape(-1)  # standardized binomial variances
            K = cells.covar_module(train).to_dense()
            K.diagonal().add_(noise).add_(1e-8)  # K + diag(noise) + 1e-8·I, without two more C × C matrices
            self._L = torch.linalg.cholesky(K)
            self._mean = cells.mean_module.constant.detach().reshape(())
            residual = (cells.train_targets - self._mean).unsqueeze(-1)
            self._alpha = torch.cholesky_solve(residual, self._L).squeeze(-1)
            # k((θ, φ_j), x_c) = σ_a² A_jc + σ_b² A'_jc exp(−½‖(θ − φ_j − o_c)/ℓ_b‖²) + σ_c² exp(−½‖(θ − θ_c)/ℓ_c‖²)
            view_sq = _scaled_sq_dist(views, self._train_view, self._la)  # M × C
            self._view_cross = self._sa2 * torch.exp(-0.5 * view_sq).mean(0)  # C: the θ-free part of a(θ)
            self._offset_weight = torch.exp(-0.5 * _scaled_sq_dist(views, self._train_view, self._lb[:2]))  # M × C
            pairs_a = torch.exp(-0.5 * _scaled_sq_dist(views, views, self._la))
            self._view_prior = self._sa2 * pairs_a.mean()
            self._pair_weight = torch.exp(-0.5 * _scaled_sq_dist(views, views, self._lb[:2]))  # M × M
            self._view_diff = views.unsqueeze(1) - views.unsqueeze(0)  # M × M × 2: φ_j − φ_l
        tf = cells.outcome_transform
        self._loc, self._scale = tf.means.reshape(()).detach(), tf.stdvs.reshape(()).detach()
        self._cached: tuple[dict[tuple[float, float], int], Tensor, Tensor] | None = None

    @property
    def num_outputs(self) -> int:
        return 1

    @property
    def batch_shape(self) -> torch.Size:
        return torch.Size([])

    # ------------------------------------------------------------------ the closed form

    def _cross(self, theta: Tensor) -> Tensor:
        """a(θ) for θ (… × 2) → (… × C): the covariance of J(θ) with every observed cell (standardized)."""
        lb = self._lb[2:]
        offsets = theta.unsqueeze(-2) - self.views  # … × M × 2: θ − φ_j
        diff = (offsets.unsqueeze(-2) - self._train_offset) / lb  # … × M × C × 2
        part = self._offset_weight * torch.exp(-0.5 * diff.pow(2).sum(-1))  # … × M × C
        own = torch.exp(-0.5 * ((theta.unsqueeze(-2) - self._train_theta) / self._lc).pow(2).sum(-1))  # … × C
        return self._view_cross + self._sb2 * part.mean(-2) + self._sc2 * own

    def _stationary_prior(self, delta: Tensor) -> Tensor:
        """Cov[J(θ), J(θ − Δ)] under the prior (standardized) for Δ (… × 2): it depends on Δ alone.

        (1/M²) Σ_{j,l} k((θ, φ_j), (θ', φ_l))
            = σ_a² mean_{j,l} A_jl + σ_b² mean_{j,l} A'_jl exp(−½ ‖(Δ − φ_j + φ_l)/ℓ‖²).
        """
        shifted = (delta.unsqueeze(-2).unsqueeze(-2) - self._view_diff) / self._lb[2:]  # … × M × M × 2
        part = self._pair_weight * torch.exp(-0.5 * shifted.pow(2).sum(-1))
        own = torch.exp(-0.5 * (delta / self._lc).pow(2).sum(-1))
        return self._view_prior + self._sb2 * part.mean((-1, -2)) + self._sc2 * own

    def _prior(self, theta_a: Tensor, theta_b: Tensor) -> Tensor:
        """Cov[J(θ_a), J(θ_b)] under the prior: (… × qa × 2), (… × qb × 2) → (… × qa × qb)."""
        return self._stationary_prior(theta_a.unsqueeze(-2) - theta_b.unsqueeze(-3))

    def _whiten(self, a: Tensor) -> Tensor:
        """L⁻¹ aᵀ as rows: (… × q × C) → (… × q × C), one triangular solve for the whole batch."""
        flat = a.reshape(-1, a.shape[-1]).T  # C × (…q)
        v = torch.linalg.solve_triangular(self._L, flat, upper=False)
        return v.T.reshape(a.shape)

    def _joint(self, theta: Tensor) -> tuple[Tensor, Tensor]:
        """Mean (… × q) and covariance (… × q × q) of J at θ (… × q × 2), in rate units."""
        a = self._cross(theta)  # … × q × C
        v = self._whiten(a)  # … × q × C
        mean = self._mean + a @ self._alpha
        cov = self._prior(theta, theta) - v @ v.transpose(-1, -2)
        cov = 0.5 * (cov + cov.transpose(-1, -2))
        return self._loc + self._scale * mean, self._scale**2 * cov

    # ------------------------------------------------------------------ BoTorch's interface

    def _cross_table(self, theta: Tensor) -> Tensor:
        """a(θ) for a finite set (n × 2) → (n × C), through the grid of its distinct h and v values.

        The SE factor splits over the two angles, so on the grid H × V of distinct coordinates
        a(h, v)_c = mean_j A'_jc E^h_jc(h) E^v_jc(v) is one batched matrix product over the cells c.
        """
        hs, h_index = torch.unique(theta[:, 0], return_inverse=True)
        vs, v_index = torch.unique(theta[:, 1], return_inverse=True)
        if len(hs) * len(vs) > 4 * len(theta) + 64:  # scattered views: the grid would be mostly waste
            return torch.cat([self._cross(theta[i : i + 16]) for i in range(0, len(theta), 16)])
        lb = self._lb[2:]

        def factor(values: Tensor, d: int) -> Tensor:  # C × len(values) × M
            x = values.view(-1, 1, 1) - self.views[:, d].view(1, -1, 1) - self._train_offset[:, d].view(1, 1, -1)
            return torch.exp(-0.5 * (x / lb[d]) ** 2).permute(2, 0, 1)

        def own(values: Tensor, d: int) -> Tensor:  # C × len(values)
            return torch.exp(-0.5 * ((values.view(1, -1) - self._train_theta[:, d].view(-1, 1)) / self._lc[d]) ** 2)

        weighted_h = factor(hs, 0) * self._offset_weight.T.unsqueeze(1)  # C × H × M
        grid = self._sb2 * torch.bmm(weighted_h, factor(vs, 1).transpose(1, 2)) / len(self.views)  # C × H × V
        grid = grid + self._sc2 * own(hs, 0).unsqueeze(-1) * own(vs, 1).unsqueeze(-2)
        return self._view_cross + grid[:, h_index, v_index].T  # n × C

    def _prior_table(self, theta: Tensor) -> Tensor:
        """The prior covariance of J over a finite set (n × 2), through the grid of distinct differences.

        Cov[J(θ_a), J(θ_b)] depends on Δ = θ_a − θ_b alone and its SE factor splits over the angles:
        mean_{j,l} A'_jl E^h_jl(Δ_h) E^v_jl(Δ_v) is one matrix product over the view pairs (j, l).
        """
        delta = theta.unsqueeze(1) - theta.unsqueeze(0)  # n × n × 2
        dh, h_index = torch.unique(torch.round(delta[..., 0] * 1e9) / 1e9, return_inverse=True)
        dv, v_index = torch.unique(torch.round(delta[..., 1] * 1e9) / 1e9, return_inverse=True)
        lb = self._lb[2:]
        pair_h = self._view_diff[..., 0].reshape(-1)
        pair_v = self._view_diff[..., 1].reshape(-1)
        e_h = torch.exp(-0.5 * ((dh.unsqueeze(-1) - pair_h) / lb[0]) ** 2) * self._pair_weight.reshape(-1)
        e_v = torch.exp(-0.5 * ((dv.unsqueeze(-1) - pair_v) / lb[1]) ** 2)
        table = self._sb2 * (e_h @ e_v.T) / pair_h.numel()  # distinct Δ_h × distinct Δ_v
        own = torch.exp(-0.5 * (dh / self._lc[0]) ** 2).unsqueeze(-1) * torch.exp(-0.5 * (dv / self._lc[1]) ** 2)
        return self._view_prior + (table + self._sc2 * own)[h_index, v_index]

    def _set_posterior(self, theta: Tensor) -> tuple[Tensor, Tensor]:
        """Mean of J (n, rate units) and the whitened cross-covariance L⁻¹ a(θ)ᵀ (C × n) on a finite set."""
        cross = self._cross_table(theta)
        v = torch.linalg.solve_triangular(self._L, cross.T, upper=False)  # C × n
        return self._loc + self._scale * (self._mean + cross @ self._alpha), v

    def cache(self, theta: Tensor) -> None:
        """Compute J's joint posterior on a finite set of views (n × 2) once, for an acquisition over it."""
        theta = torch.as_tensor(theta, dtype=DTYPE)
        with torch.no_grad():
            mean, v = self._set_posterior(theta)
            cov = self._scale**2 * (self._prior_table(theta) - v.T @ v)
        index = {_key(x): i for i, x in enumerate(theta)}
        self._cached = (index, mean, 0.5 * (cov + cov.T))

    def marginals(self, theta: Tensor) -> tuple[Tensor, Tensor]:
        """Posterior mean and standard deviation of J at each view of ``theta`` (n × 2), in rate units."""
        theta = torch.as_tensor(theta, dtype=DTYPE).reshape(-1, 2)
        with torch.no_grad():
            mean, v = self._set_posterior(theta)
            prior = self._stationary_prior(torch.zeros(1, 2, dtype=DTYPE))
            var = self._scale**2 * (prior - v.pow(2).sum(0))
        return mean, var.clamp_min(0).sqrt()

    def _lookup(self, X: Tensor) -> tuple[Tensor, Tensor] | None:
        if self._cached is None or X.requires_grad:
            return None
        index, mean, cov = self._cached
        try:
            idx = torch.tensor([index[_key(x)] for x in X.reshape(-1, 2)]).reshape(X.shape[:-1])
        except KeyError:
            return None
        return mean[idx], cov[idx.unsqueeze(-1), idx.unsqueeze(-2)]

    def posterior(self, X: Tensor, output_indices=None, observation_noise=False, posterior_transform=None, **kwargs):
        """The joint Gaussian posterior of J at the q views of each batch of X (… × q × 2), in rate units."""
        if posterior_transform is not None:
            raise NotImplementedError("ViewMeanGP already is the mean over the views: give no posterior_transform")
        X = torch.as_tensor(X, dtype=DTYPE)
        found = self._lookup(X)
        mean, cov = found if found is not None else self._joint(X)
        cov = cov + 1e-9 * torch.eye(X.shape[-2], dtype=DTYPE)
        return GPyTorchPosterior(MultivariateNormal(mean, cov))

    def fitted_hyperparameters(self) -> dict[str, object]:
        """Fitted hyperparameters in plain numbers (lengthscales in normalized units)."""
        view_part, offset_part, theta_part = self.cells.covar_module.kernels
        ls = offset_part.base_kernel.lengthscale.detach().reshape(-1).tolist()
        return {
            "model": "composite",
            "view_lengthscale": view_part.base_kernel.lengthscale.detach().reshape(-1).tolist(),
            "view_outputscale": float(view_part.outputscale.detach()),
            "offset_lengthscale": ls,
            "offset_outputscale": float(offset_part.outputscale.detach()),
            "reach_deg": [ls[2] * SPAN_DEG[0], ls[3] * SPAN_DEG[1]],  # how far a fine-tune's effect carries
            "fine_tune_lengthscale": theta_part.base_kernel.lengthscale.detach().reshape(-1).tolist(),
            "fine_tune_outputscale": float(theta_part.outputscale.detach()),
            "cells": int(self.cells.train_inputs[0].shape[0]),
        }


def _scale_and_lengthscale(part: ScaleKernel) -> tuple[Tensor, Tensor]:
    """σ² and ℓ of one SE part, with the input-noise kernel's amplitude and effective lengthscale folded in."""
    scale = part.outputscale.detach().reshape(())
    base = part.base_kernel
    if isinstance(base, InputNoiseRBFKernel):
        return scale * base.amplitude().detach().reshape(()), base.effective_lengthscale().detach().reshape(-1)
    return scale, base.lengthscale.detach().reshape(-1)


def _scaled_sq_dist(a: Tensor, b: Tensor, lengthscale: Tensor) -> Tensor:
    """‖(a_i − b_j) / ℓ‖² for a (n × d), b (m × d) → (n × m)."""
    return ((a.unsqueeze(-2) - b) / lengthscale).pow(2).sum(-1)


def _key(x: Tensor) -> tuple[float, float]:
    return (round(float(x[0]), 9), round(float(x[1]), 9))


def fit_composite(
    thetas: Tensor,
    views: Tensor,
    successes: Tensor,
    trials: Tensor,
    config: GPConfig,
    seed: int = 0,
) -> ViewMeanGP:
    """Fit the composite GP to per-view counts and return the posterior of their mean over the views.

    Args:
        thetas: the fine-tuned views θ_i, normalized (N × 2).
        views: the objective views φ_j, normalized (M × 2), the same for every θ_i.
        successes, trials: counts per cell (N × M).
        config: the surrogate's settings (binomial noise floor, placement noise, ``fit_cells``).
        seed: seeds the subset of cells the hyperparameters are fitted on and the fit's restarts.
    """
    thetas = torch.as_tensor(thetas, dtype=DTYPE)
    views = torch.as_tensor(views, dtype=DTYPE)
    s = torch.as_tensor(successes, dtype=DTYPE).reshape(-1, 1)
    n = torch.as_tensor(trials, dtype=DTYPE).reshape(-1, 1)
    X = cell_features(thetas.unsqueeze(0), views).reshape(-1, N_FEATURES)
    Y = s / n
    Yvar = binomial_yvar(s, n, config.yvar_floor)
    with torch.random.fork_rng(), warnings.catch_warnings():
        torch.manual_seed(seed)
        warnings.simplefilter("ignore")
        if len(X) > config.fit_cells:
            subset = torch.randperm(len(X), generator=torch.Generator().manual_seed(seed))[: config.fit_cells]
            fitted = _cell_gp(X[subset], Y[subset], Yvar[subset], config)
        else:
            fitted = _cell_gp(X, Y, Yvar, config)
        fit_gpytorch_mll(ExactMarginalLogLikelihood(fitted.likelihood, fitted), optimizer_kwargs=_fit_options(config))
        if len(X) > config.fit_cells:
            full = _cell_gp(X, Y, Yvar, config)
            full.covar_module.load_state_dict(fitted.covar_module.state_dict())
            full.mean_module.load_state_dict(fitted.mean_module.state_dict())
            fitted = full
    fitted.eval()
    return ViewMeanGP(fitted, views)


def _fit_options(config: GPConfig) -> dict[str, object]:
    """L-BFGS-B options of the hyperparameter fit: at most ``config.fit_iterations`` iterations."""
    return {"options": {"maxiter": config.fit_iterations}}


def per_view_matrix(
    per_view: Sequence[Sequence[tuple[tuple[float, float], int, int]]],
) -> tuple[list[tuple[float, float]], Tensor, Tensor]:
    """The objective views (in the first row's order) and N × M successes and trials of per-view rows.

    Each row is ``[(view, successes, trials), …]`` with every objective view once; rows must name
    the same views (a one-line ``ValueError`` otherwise).
    """
    if not per_view:
        raise ValueError("no per-view results to fit")
    views = [tuple(v) for v, _, _ in per_view[0]]
    index = {v: j for j, v in enumerate(views)}
    s = torch.zeros(len(per_view), len(views), dtype=DTYPE)
    n = torch.zeros_like(s)
    for i, row in enumerate(per_view):
        if len(row) != len(views) or any(tuple(v) not in index for v, _, _ in row):
            raise ValueError(f"per-view result {i} is for other views than the first: give every result the same views")
        for v, succ, tri in row:
            s[i, index[tuple(v)]] = succ
            n[i, index[tuple(v)]] = tri
    return views, s, n
