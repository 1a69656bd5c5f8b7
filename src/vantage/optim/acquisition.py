"""Batch acquisition: BoTorch q-UCB (or q-LogNEI) over ν ∈ [0, 1]², with pending views and optional finite candidates.

q-UCB (Wilson et al., 2017, *The reparameterization trick for acquisition functions*, App. A):

    α(X) = E_{ξ ~ N(μ(X), (βπ/2) Σ(X))} [ max_i ( μ_i + |ξ_i − μ_i| ) ],

estimated with quasi-MC base samples; for q = 1 it equals μ + sqrt(β) σ. Views that were suggested
but not observed yet are passed as ``X_pending``: they join every candidate batch inside the max,
so a new batch gains nothing by repeating them and a second ask before the tell gives other views.

q-LogNEI (Ament et al., 2023, *Unexpected improvements to expected improvement*) is the alternative
(``kind="qlognei"``): the log of the expected improvement of the batch over the best posterior value at
the observed views, integrated over their noise; it needs no β.

Speed: the batch is optimized jointly (q·2 dims) with multi-start L-BFGS-B. The reference code's
``num_restarts=200, raw_samples=512`` takes 20–50 s per step for q = 8 on a 2-core CPU; the
defaults here (``num_restarts=8, raw_samples=256``) reach the same acquisition value to well within
1% (see ``benchmarks/bo_step.py``) in about a second.
"""

from __future__ import annotations

import warnings
from typing import Literal

import torch
from botorch.acquisition import qLogNoisyExpectedImprovement, qUpperConfidenceBound
from botorch.acquisition.acquisition import AcquisitionFunction
from botorch.models.model import Model
from botorch.optim import optimize_acqf, optimize_acqf_discrete
from botorch.sampling import SobolQMCNormalSampler
from pydantic import BaseModel, ConfigDict, Field
from torch import Tensor

DTYPE = torch.double
UNIT_BOUNDS = torch.tensor([[0.0, 0.0], [1.0, 1.0]], dtype=DTYPE)


class AcquisitionConfig(BaseModel):
    """q-UCB settings (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["qucb", "qlognei"] = Field("qucb", description="q-UCB (the paper's) or q-LogNEI")
    beta: float = Field(1.0, gt=0, description="q-UCB exploration weight β (the reference code: 0.3)")
    num_restarts: int = Field(8, ge=1)
    raw_samples: int = Field(256, ge=1)
    mc_samples: int = Field(256, ge=16, description="quasi-MC base samples of q-UCB")
    maxiter: int = Field(200, ge=1, description="L-BFGS-B iterations per restart")


#: The reference code's call: ``optimize_acqf(num_restarts=200, raw_samples=512)`` with BoTorch's default
#: 512 MC samples for q-UCB (BoTorch's default ``batch_limit`` already optimizes all restarts together).
REFERENCE_SETTINGS = AcquisitionConfig(num_restarts=200, raw_samples=512, mc_samples=512)


def make_qucb(model: Model, beta: float, X_pending: Tensor | None, mc_samples: int, seed: int) -> qUpperConfidenceBound:
    """q-UCB with fixed, seeded Sobol base samples (so its value is a deterministic function of X)."""
    sampler = SobolQMCNormalSampler(sample_shape=torch.Size([mc_samples]), seed=seed)
    pending = None if X_pending is None or len(X_pending) == 0 else torch.as_tensor(X_pending, dtype=DTYPE)
    return qUpperConfidenceBound(model, beta=beta, sampler=sampler, X_pending=pending)


def make_acquisition(
    model: Model, config: AcquisitionConfig, X_pending: Tensor | None, seed: int, X_baseline: Tensor | None = None
) -> AcquisitionFunction:
    """The configured batch acquisition with seeded base samples; q-LogNEI needs the observed views ``X_baseline``."""
    if config.kind == "qucb":
        return make_qucb(model, config.beta, X_pending, config.mc_samples, seed)
    if X_baseline is None or len(X_baseline) == 0:
        raise ValueError("q-LogNEI needs the observed views (X_baseline)")
    sampler = SobolQMCNormalSampler(sample_shape=torch.Size([config.mc_samples]), seed=seed)
    pending = None if X_pending is None or len(X_pending) == 0 else torch.as_tensor(X_pending, dtype=DTYPE)
    baseline = torch.as_tensor(X_baseline, dtype=DTYPE)
    return qLogNoisyExpectedImprovement(model, baseline, sampler=sampler, X_pending=pending, cache_root=False)


def optimize_qucb(
    model: Model,
    q: int,
    config: AcquisitionConfig,
    seed: int,
    X_pending: Tensor | None = None,
    candidates: Tensor | None = None,
    X_baseline: Tensor | None = None,
) -> tuple[Tensor, float]:
    """The batch of q normalized views (q × 2) maximizing the acquisition (q-UCB by default), and its value.

    With ``candidates`` (m × 2, normalized) the batch is chosen from that finite set by sequential
    greedy maximization without repeats (BoTorch ``optimize_acqf_discrete``); otherwise it is
    optimized jointly over [0, 1]². Everything random (raw samples, restarts, MC base samples) is
    seeded by ``seed``.
    """
    with torch.random.fork_rng(), warnings.catch_warnings():
        torch.manual_seed(seed)
        warnings.simplefilter("ignore")
        acq = make_acquisition(model, config, X_pending, seed, X_baseline)
        if candidates is not None:
            choices = torch.as_tensor(candidates, dtype=DTYPE)
            q = min(q, len(choices))
            X, _ = optimize_acqf_discrete(acq, q=q, choices=choices, unique=True)
        else:
            X, _ = optimize_acqf(
                acq,
                bounds=UNIT_BOUNDS,
                q=q,
                num_restarts=config.num_restarts,
                raw_samples=config.raw_samples,
                options={"maxiter": config.maxiter, "batch_limit": config.num_restarts},
            )
        with torch.no_grad():
            value = float(acq(X.unsqueeze(0)).item())
    return X.detach().clamp(0.0, 1.0), value
