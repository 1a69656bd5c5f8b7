"""Bayesian optimization over camera viewpoints: GP surrogate, input-noise kernel, q-UCB, strategies, stopping."""

from vantage.optim.acquisition import AcquisitionConfig, optimize_qucb
from vantage.optim.models import GPConfig, fit_gp
from vantage.optim.stopping import StoppingConfig, StopState, check_stopping
from vantage.optim.strategies import (
    PRESETS,
    STRATEGIES,
    Observation,
    Strategy,
    StrategyConfig,
    make_strategy,
    preset_config,
)

__all__ = [
    "PRESETS",
    "STRATEGIES",
    "AcquisitionConfig",
    "GPConfig",
    "Observation",
    "StopState",
    "StoppingConfig",
    "Strategy",
    "StrategyConfig",
    "check_stopping",
    "fit_gp",
    "make_strategy",
    "optimize_qucb",
    "preset_config",
]
