"""Fig. 6: the views a search evaluated, coloured by success and sized by round."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from vantage.pipeline.run_results import StrategyResult, TrialResult
from vantage.report.figures.common import (
    PANEL_H,
    PANEL_W,
    RATE_SCALE,
    PathLike,
    best_trial,
    empty_panel,
    legend_key,
    mark_best,
    mark_default,
    panel_figure,
    rate_colourbar,
    save_figure,
    theta_axes,
)


def _round_sizes(rounds: Iterable[int]) -> dict[int, float]:
    """Marker area per round: the first round smallest, the latest largest."""
    ordered = sorted(set(rounds))
    if len(ordered) == 1:
        return {ordered[0]: 60.0}
    return {r: 18.0 + 102.0 * i / (len(ordered) - 1) for i, r in enumerate(ordered)}


def _size_legend(ax: Axes, sizes: Mapping[int, float], extra: Sequence[Line2D]) -> None:
    rounds = sorted(sizes)
    if len(rounds) > 5:
        picks = np.unique(np.linspace(0, len(rounds) - 1, 5).round().astype(int))
        rounds = [rounds[i] for i in picks]
    grey = {"markerfacecolor": "0.75", "markeredgecolor": "black", "markeredgewidth": 0.6}
    handles = [legend_key(f"round {r}", "o", markersize=math.sqrt(sizes[r]), **grey) for r in rounds] + list(extra)
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.2),
        ncols=len(handles) if len(handles) <= 6 else math.ceil(len(handles) / 2),
        fontsize=7,
        frameon=False,
        handletextpad=0.3,
        columnspacing=1.0,
    )


def _draw_progression(
    ax: Axes, trials: Sequence[TrialResult], title: str, best: TrialResult | None, ylabel: bool
) -> None:
    theta_axes(ax, title, ylabel=ylabel)
    mark_default(ax)
    if not trials:
        empty_panel(ax, "no trials yet", -22)
        return
    sizes = _round_sizes(t.round or 0 for t in trials)
    extra: list[Line2D] = []
    # latest rounds (largest dots) first, so the earlier, smaller dots stay visible on top of them
    for trial in sorted(trials, key=lambda t: -(t.round or 0)):
        if not trial.searched:
            continue
        hs, vs = zip(*trial.searched, strict=True)
        size = sizes[trial.round or 0]
        rate = trial.done_rate()
        if rate is not None:
            ax.scatter(hs, vs, c=[rate] * len(hs), **RATE_SCALE, s=size, edgecolors="black", linewidths=0.6, zorder=4)
        else:
            marker = "x" if trial.state == "failed" else "o"
            kw = {"c": "0.45"} if marker == "x" else {"facecolors": "none", "edgecolors": "0.45"}
            ax.scatter(hs, vs, marker=marker, s=size, linewidths=1.0, zorder=4, **kw)
    states = {t.state for t in trials}
    if "failed" in states:
        extra.append(legend_key("failed", "x", color="0.45"))
    if "pending" in states:
        extra.append(legend_key("pending", "o", markerfacecolor="none", color="0.45"))
    best = best if best is not None else best_trial(trials)
    if best is not None:
        mark_best(ax, best.views, best.done_rate())
        extra.append(
            legend_key("best", "*", markersize=12, markerfacecolor="0.75", markeredgecolor="gold", markeredgewidth=1.5)
        )
    extra.append(legend_key("default (0, 0)", "s", markersize=8, markerfacecolor="none", markeredgecolor="black"))
    _size_legend(ax, sizes, extra)


def bo_progression(trials: Sequence[TrialResult], path: PathLike, title: str, best: TrialResult | None = None) -> Path:
    """Fig. 6 for one strategy: each evaluated view coloured by success, sized by round, best as a star.

    A VR trial (one fine-tune on several views) draws all its views in the trial's colour.
    ``best`` defaults to the done trial with the highest rate.
    """
    fig, (ax,) = panel_figure(1, 1)
    _draw_progression(ax, trials, title, best, ylabel=True)
    rate_colourbar(fig, [ax])
    return save_figure(fig, path)


def bo_progression_grid(strategies: Sequence[StrategyResult], path: PathLike, title: str | None = None) -> Path:
    """Fig. 6 for every strategy, one panel each (its trials, its best trial starred)."""
    strategies = list(strategies) or [StrategyResult(name="(no strategies)")]
    fig, axes = panel_figure(len(strategies), 2, panel=(PANEL_W, PANEL_H + 0.55))
    for i, (ax, strat) in enumerate(zip(axes, strategies, strict=True)):
        n_views = max((len(t.views) for t in strat.trials), default=1)
        label = strat.name + (f" ({n_views} views per fine-tune)" if n_views > 1 else "")
        _draw_progression(ax, strat.trials, label, strat.best, ylabel=i % 2 == 0)
    rate_colourbar(fig, axes)
    default = "Views evaluated: colour = success, size = round"
    if len(strategies) > 1:
        default = "Views evaluated per strategy: colour = success rate, size = round"
    fig.suptitle(title or default, fontsize=12)
    return save_figure(fig, path)
