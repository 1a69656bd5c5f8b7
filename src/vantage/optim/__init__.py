"""Bayesian optimization over camera viewpoints: GP surrogate, input-noise kernel, q-UCB, strategies, stopping."""

import warnings

# linear_operator (under gpytorch) calls torch.jit.script at import, which torch 2.14 deprecates with a
# FutureWarning in every process that imports the optimizer; it is not ours to fix and says nothing to users.
warnings.filterwarnings("ignore", message=r"`torch.jit.script` is deprecated", category=FutureWarning)

# ruff: noqa: E402 (the imports below come after the warning filter on purpose)
from vantage.optim.acquisition import AcquisitionConfig, optimize_qucb
from vantage.optim.models import GPConfig, fit_gp
from vantage.optim.stopping import StoppingConfig, StopState, check_stopping
from vantage.optim.strategies import (
    PRESETS,
    Observation,
    Strategy,
    StrategyConfig,
    make_strategy,
    preset_config,
    register_strategy,
    strategy_class,
    strategy_names,
)

__all__ = [
    "PRESETS",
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
    "register_strategy",
    "strategy_class",
    "strategy_names",
]
