"""The GP surrogate: BoTorch ``SingleTaskGP`` on ν ∈ [0, 1]² with an SE (RBF, ARD) kernel.

Each observation is a success rate y = s/n from n binary trials, so its sampling variance is
binomial, Var[y] = p(1 − p)/n. With ``noise="binomial"`` that variance is passed as
``train_Yvar`` (a fixed, heteroskedastic noise; BoTorch standardizes it together with Y), with
p estimated by the Jeffreys posterior mean p̃ = (s + ½)/(n + 1) so that 0/n and n/n do not get
zero noise, and floored at ``yvar_floor``. Under shared evaluation scenes (``scenes="shared"``) the n
trials of an objective are not n independent draws: they are K views of n/K scenes, so the variance
passed is p̃(1 − p̃)/(n/K), its bound over scene means (:mod:`vantage.intervals`). ``noise="learned"``
fits one homoskedastic noise level instead (what the reference code does). ``noise_deg > 0`` swaps the kernel for the
input-noise SE kernel of Theorem 3 (:class:`~vantage.optim.kernels.InputNoiseRBFKernel`).

References: Rasmussen & Williams (2006), *Gaussian Processes for Machine Learning*, ch. 2, 5;
Balandat et al. (2020), *BoTorch*, NeurIPS; Hvarfner et al. (2024), *Vanilla Bayesian
Optimization Performs Great in High Dimensions* (the dimension-scaled lengthscale prior).
"""

from __future__ import annotations

import math
import warnings
from typing import Literal

import numpy as np
import torch
from botorch.fit import fit_gpytorch_mll
from botorch.models import SingleTaskGP
from botorch.models.transforms.outcome import Standardize
from botorch.models.utils.gpytorch_modules import get_covar_module_with_dim_scaled_prior
from gpytorch.constraints import GreaterThan
from gpytorch.kernels import ScaleKernel
from gpytorch.mlls import ExactMarginalLogLikelihood
from gpytorch.priors import GammaPrior, LogNormalPrior
from pydantic import BaseModel, ConfigDict, Field
from torch import Tensor

from vantage.intervals import SceneDesign
from vantage.optim.kernels import InputNoiseRBFKernel, noise_deg_to_unit

DTYPE = torch.double


class GPConfig(BaseModel):
    """Surrogate settings (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    noise: Literal["binomial", "learned"] = "binomial"
    yvar_floor: float = Field(1e-4, gt=0, description="lower bound on each observation's variance (rate units)")
    scenes: SceneDesign = Field(
        "per_view", description="how the objective's scenes were drawn: sets how many independent draws it holds"
    )
    noise_deg: float = Field(0.0, ge=0, le=45, description="camera placement noise σ_x in degrees (Theorem 3)")
    fit_iterations: int = Field(
        80, ge=5, le=10_000, description="composite model: most L-BFGS-B iterations of its hyperparameter fit"
    )
    fit_cells: int = Field(
        256, ge=16, le=100_000, description="composite model: most (θ, φ) cells its hyperparameters are fitted on"
    )


def binomial_yvar(successes: Tensor, trials: Tensor, floor: float, draws: Tensor | None = None) -> Tensor:
    """Var[s/n] = p̃(1 − p̃)/d with p̃ = (s + ½)/(n + 1), floored at ``floor``; ``d`` the independent draws
    behind the rate (default: its trials n)."""
    p = (successes + 0.5) / (trials + 1.0)
    return torch.clamp(p * (1.0 - p) / (trials if draws is None else draws), min=floor)


def make_covar_module(config: GPConfig, dim: int = 2) -> ScaleKernel:
    """σ_f² · SE-ARD kernel with BoTorch's dimension-scaled lengthscale prior (input-noise SE if noise_deg > 0)."""
    base = get_covar_module_with_dim_scaled_prior(ard_num_dims=dim)
    if config.noise_deg > 0:
        prior = LogNormalPrior(loc=math.sqrt(2) + 0.5 * math.log(dim), scale=math.sqrt(3))
        base = InputNoiseRBFKernel(
            sigma_x=noise_deg_to_unit(config.noise_deg),
            ard_num_dims=dim,
            lengthscale_prior=prior,
            lengthscale_constraint=GreaterThan(2.5e-2, transform=None, initial_value=prior.mode),
        )
    return ScaleKernel(base, outputscale_prior=GammaPrior(2.0, 0.15))


def fit_gp(
    X: Tensor, successes: Tensor, trials: Tensor, config: GPConfig, seed: int = 0, draws: Tensor | None = None
) -> SingleTaskGP:
    """Fit a GP to success rates s/n observed at normalized views X (n × 2) by maximizing the marginal likelihood.

    ``draws``: the independent draws behind each rate (default: its trials), which set its binomial noise.

    The fit (L-BFGS-B on the MAP objective, BoTorch's ``fit_gpytorch_mll``) is deterministic
    given the data; ``seed`` seeds the random restarts BoTorch uses if the first fit fails.
    """
    X = torch.as_tensor(X, dtype=DTYPE)
    s = torch.as_tensor(successes, dtype=DTYPE).reshape(-1, 1)
    n = torch.as_tensor(trials, dtype=DTYPE).reshape(-1, 1)
    Y = s / n
    d = None if draws is None else torch.as_tensor(draws, dtype=DTYPE).reshape(-1, 1)
    Yvar = binomial_yvar(s, n, config.yvar_floor, d) if config.noise == "binomial" else None
    model = SingleTaskGP(
        X,
        Y,
        train_Yvar=Yvar,
        covar_module=make_covar_module(config, X.shape[-1]),
        outcome_transform=Standardize(m=1),
    )
    mll = ExactMarginalLogLikelihood(model.likelihood, model)
    with torch.random.fork_rng(), warnings.catch_warnings():
        torch.manual_seed(seed)
        warnings.simplefilter("ignore")
        fit_gpytorch_mll(mll)
    model.eval()
    return model


def hyperparameters(model: SingleTaskGP) -> dict[str, object]:
    """Fitted hyperparameters in plain numbers (lengthscales in normalized units and in degrees)."""
    if hasattr(model, "fitted_hyperparameters"):
        return model.fitted_hyperparameters()
    kernel = model.covar_module
    base = kernel.base_kernel
    ls = base.lengthscale.detach().reshape(-1).tolist()
    out: dict[str, object] = {
        "lengthscale": ls,
        "lengthscale_deg": [ls[0] * 180.0, ls[1] * 90.0] if len(ls) == 2 else None,
        "outputscale": float(kernel.outputscale.detach()),
    }
    noise = getattr(model.likelihood, "noise", None)
    if noise is not None and noise.numel() == 1:
        out["noise"] = float(noise.detach())
    if isinstance(base, InputNoiseRBFKernel):
        out["sigma_x"] = base.sigma_x.tolist()
    return out


def posterior_mean_std(model: SingleTaskGP, X: Tensor) -> tuple[Tensor, Tensor]:
    """Posterior mean and standard deviation of the latent success f at X (rate units).

    A model with its own ``marginals(X)`` (the composite model) computes them itself.
    """
    if hasattr(model, "marginals"):
        return model.marginals(X)
    with torch.no_grad():
        post = model.posterior(torch.as_tensor(X, dtype=DTYPE))
        return post.mean.reshape(-1), post.variance.clamp_min(0).sqrt().reshape(-1)


def posterior_snapshot(
    model: SingleTaskGP, n_obs: int, acq_value: float | None, n_h: int = 19, n_v: int = 10
) -> dict[str, object]:
    """A small JSON-able picture of the GP: hyperparameters and the posterior on an n_h × n_v grid of Θ.

    The study store keeps one per BO round; the report draws its posterior maps from them.
    """
    hs = np.linspace(0.0, 1.0, n_h)
    vs = np.linspace(0.0, 1.0, n_v)
    grid = torch.tensor([(h, v) for v in vs for h in hs], dtype=DTYPE)
    mu, sd = posterior_mean_std(model, grid)
    return {
        "n_obs": n_obs,
        "acq_value": acq_value,
        "hyperparameters": hyperparameters(model),
        "grid_h": [float(x) for x in (hs - 0.5) * 180.0],
        "grid_v": [float(x) for x in (vs - 0.5) * 90.0],
        "mean": [round(float(x), 5) for x in mu],
        "std": [round(float(x), 5) for x in sd],
    }
