"""Viewpoint-search strategies behind one ask/tell interface (:class:`Strategy`), found by name.

The built-in strategies (the paper's method and its baselines, Sec. IV), one family per module:

* :mod:`.single_view` — one view per fine-tune:

  * ``vantage``: an initial design (seeded random views as in the paper, or scrambled Sobol), then
    a GP with SE kernel and batch q-UCB with the pending views as ``X_pending``.
  * ``random``: seeded uniform random views (the paper's "standard" fine-tuning).
  * ``grid``: a cell-centred grid with as many views as the budget, in space-filling order.
  * ``default``: the default view only (the base policy π0, nothing to search).
* :mod:`.grouped` — several views in one fine-tune, laid out at once:

  * ``vr``: viewpoint randomization: each ask is one fine-tune on ``vr_views`` random views at once.
  * ``grid_set``: one fine-tune on ``vr_views`` space-filling views at once (grid-K, VR's fair twin).
* :mod:`.sets` — several views in one fine-tune, chosen by search:

  * ``vantage_set``: K views chosen one stage at a time; stage k runs ``vantage`` over θ, each θ
    fine-tuned on D0 ∪ D_S ∪ Dθ with S the views the earlier stages chose (always from π0).
  * ``vantage_cover``: K views from one ``vantage`` search of single-view fine-tunes: the K whose
    per-view results together cover the objective's views best (:mod:`vantage.optim.coverage`),
    then one fine-tune on all K.
* :mod:`.plans` — whole collection plans, chosen by search:

  * ``plan_search``: each suggestion is K views on a ring of some centre and spread
    (:mod:`vantage.optim.plan_family`), one fine-tune; GP + q-UCB on the plans' centroid and spread.

:mod:`.registry` finds strategies by name (other packages' through the ``vantage.strategies`` entry
point), :mod:`.config` holds their settings and presets, :mod:`.base` the interface. A new strategy is
one class in one file.
"""

# the built-in strategies register in this order: one view per fine-tune, then grouped, sets, plans
# isort: off
from vantage.optim.strategies.single_view import DefaultStrategy, GridStrategy, RandomStrategy, VantageStrategy
from vantage.optim.strategies.grouped import GridSetStrategy, VRStrategy
from vantage.optim.strategies.sets import VantageCoverStrategy, VantageSetStrategy
from vantage.optim.strategies.plans import PlanSearchStrategy

# isort: on
from vantage.optim.observations import Observation
from vantage.optim.strategies.base import Strategy
from vantage.optim.strategies.config import PRESETS, StrategyConfig, preset_config
from vantage.optim.strategies.registry import (
    ENTRY_POINT_GROUP,
    known_strategy,
    register_strategy,
    strategy_class,
    strategy_names,
    table_strategies,
)


def make_strategy(config: StrategyConfig) -> Strategy:
    """The strategy object named by ``config.strategy``."""
    return strategy_class(config.strategy)(config)


__all__ = [
    "ENTRY_POINT_GROUP",
    "PRESETS",
    "DefaultStrategy",
    "GridSetStrategy",
    "GridStrategy",
    "Observation",
    "PlanSearchStrategy",
    "RandomStrategy",
    "Strategy",
    "StrategyConfig",
    "VRStrategy",
    "VantageCoverStrategy",
    "VantageSetStrategy",
    "VantageStrategy",
    "known_strategy",
    "make_strategy",
    "preset_config",
    "register_strategy",
    "strategy_class",
    "strategy_names",
    "table_strategies",
]
