"""The report's figures: success over Θ, BO progression, convergence and the GP posterior per round.

Each function takes the typed results of :mod:`vantage.pipeline.run_results` (per-view counts, trials,
strategies; GP snapshots as their plain dicts) and writes one PNG through
:func:`vantage.fileio.atomic_path`, so a reader never sees half an image.
Figures are built on :class:`matplotlib.figure.Figure` directly (Agg canvas, no pyplot), so nothing
here touches matplotlib's global figure manager.

Orientation is the same everywhere: h grows to the right (+h swings the camera towards the robot's
left) and the overhead end of v (−45) is at the top. Success rates are coloured on one fixed 0–1 scale.
One module per figure (:mod:`.hemisphere`, :mod:`.progression`, :mod:`.convergence`,
:mod:`.posterior`), what they share in :mod:`.common`.
"""

from vantage.report.figures.common import (
    best_so_far,
    best_trial,
    per_view_rates,
    snapshot_arrays,
    strategy_colours,
    theta_axes,
)
from vantage.report.figures.convergence import convergence
from vantage.report.figures.hemisphere import hemisphere_xy, success_map
from vantage.report.figures.posterior import gp_rounds, rounds_to_show
from vantage.report.figures.progression import bo_progression, bo_progression_grid

__all__ = [
    "best_so_far",
    "best_trial",
    "bo_progression",
    "bo_progression_grid",
    "convergence",
    "gp_rounds",
    "hemisphere_xy",
    "per_view_rates",
    "rounds_to_show",
    "snapshot_arrays",
    "strategy_colours",
    "success_map",
    "theta_axes",
]
