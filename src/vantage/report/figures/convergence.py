"""Fig. 7: the best success so far against completed fine-tunes, one line per strategy."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.ticker import MaxNLocator

from vantage.pipeline.run_results import StrategyResult
from vantage.report.figures.common import PathLike, best_so_far, panel_figure, save_figure, strategy_colours


def convergence(strategies: Sequence[StrategyResult], path: PathLike, base_rate: float | None = None) -> Path:
    """Fig. 7: best success rate so far against completed fine-tunes, one step line per strategy.

    Markers sit where a strategy's best improves (and at its last fine-tune).
    ``base_rate`` (π0's rate) is drawn dashed.
    """
    fig, (ax,) = panel_figure(1, 1, panel=(6.4, 3.8))
    top = base_rate or 0.0
    drawn = 0
    for strat, colour in zip(strategies, strategy_colours(strategies), strict=True):
        curve = best_so_far(strat.trials)
        if not curve:
            continue
        x, y = zip(*curve, strict=True)
        marks = [0, *(i for i in range(1, len(y)) if y[i] > y[i - 1]), len(y) - 1]  # improvements and the end
        ax.step(
            x,
            y,
            where="post",
            color=colour,
            linewidth=1.8,
            marker="o",
            markersize=4.5,
            markevery=marks,
            label=strat.name,
        )
        top = max(top, *y)
        drawn += 1
    if base_rate is not None:
        ax.axhline(base_rate, color="0.3", linestyle="--", linewidth=1.2, label="base π0")
    if not drawn:
        ax.text(0.5, 0.5, "no completed fine-tunes yet", transform=ax.transAxes, ha="center", color="0.35")
    ax.set_ylim(0, min(1.0, top * 1.15 + 0.05) if top > 0 else 1.0)
    ax.set_xlim(left=0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("fine-tunes completed")
    ax.set_ylabel("best success rate so far")
    ax.set_title("Convergence of the best view's success rate", fontsize=11)
    ax.grid(alpha=0.3)
    if drawn or base_rate is not None:
        ax.legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return save_figure(fig, path)
