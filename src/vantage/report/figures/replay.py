"""A replay's curves: the median best-so-far of each strategy against fine-tunes, one panel per search space."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vantage.landscapes.replay import SPACES
from vantage.report.figures.common import PathLike, panel_figure, save_figure


def replay_curves(runs: Sequence[dict], path: PathLike, title: str) -> Path:
    """One panel per replay of :func:`vantage.landscapes.replay.replay_arms` (with its ``budget``):
    the median best-so-far with its interquartile band, the landscape's best dashed, 95% of it dotted."""
    fig, axes = panel_figure(len(runs), len(runs), panel=(5.0, 3.8))
    for ax, results in zip(axes, runs, strict=True):
        x = np.arange(1, results["budget"] + 1)
        for arm, stats in results["arms"].items():
            (line,) = ax.step(x, stats["median"], where="post", label=f"{arm} (95% at {stats['median_reach_95']})")
            ax.fill_between(x, stats["q25"], stats["q75"], step="post", color=line.get_color(), alpha=0.15)
        ax.axhline(results["optimum"], color="k", lw=0.8, ls="--", label="landscape best")
        ax.axhline(0.95 * results["optimum"], color="k", lw=0.6, ls=":")
        ax.set_xlabel("fine-tunes (evaluations)")
        ax.set_ylabel("recorded success of best-observed view")
        ax.set_title(f"search over {SPACES[results['mounts']]}", fontsize=9)
        ax.set_ylim(0, min(1.0, results["optimum"] * 1.25 + 0.05))
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)
