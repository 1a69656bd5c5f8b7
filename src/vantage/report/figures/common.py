"""What every figure shares: the fixed 0–1 colour scale, panels on Θ's (h, v) axes, markers, colour bars,
the writer (an atomic PNG), and the data helpers that turn results into arrays."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from vantage.fileio import atomic_path
from vantage.optim.selection import best_observed
from vantage.pipeline.run_results import StrategyResult, TrialResult, ViewCount
from vantage.viewpoints import H_RANGE, V_RANGE

DPI = 120


RATE_CMAP = "viridis"


STD_CMAP = "magma"


# keywords rather than one shared Normalize: a module-level norm would link the colourbars of every figure
RATE_SCALE = MappingProxyType({"cmap": RATE_CMAP, "vmin": 0.0, "vmax": 1.0})


H_LABEL = "h (°)"


V_LABEL = "v (°), −45 = overhead at top"


RATE_LABEL = "success rate"


PANEL_W, PANEL_H = 5.4, 3.1  # inches of one (h, v) panel with its labels


#: each built-in strategy's colour in every figure (a strategy from a plugin takes a spare one)
STRATEGY_COLOURS = {
    "vantage": "tab:red",
    "random": "tab:blue",
    "grid": "tab:green",
    "vr": "tab:purple",
    "grid_set": "tab:olive",
    "vantage_set": "tab:orange",
    "vantage_cover": "tab:brown",
    "plan_search": "tab:cyan",
}
SPARE_COLOURS = ("tab:orange", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")


Record = Mapping[str, Any]


PathLike = str | os.PathLike[str]


T = TypeVar("T")


def best_so_far(trials: Iterable[TrialResult]) -> list[tuple[int, float]]:
    """(completed fine-tunes, best rate so far) after each done trial, in suggestion order."""
    out: list[tuple[int, float]] = []
    best = -math.inf
    for trial in trials:
        rate = trial.done_rate()
        if rate is None:
            continue
        best = max(best, rate)
        out.append((len(out) + 1, best))
    return out


def best_trial(trials: Sequence[TrialResult]) -> TrialResult | None:
    """The done trial with the highest rate (ties: more rollouts, then the earlier one)."""
    done = [(i, t) for i, t in enumerate(trials) if t.done_rate() is not None]
    if not done:
        return None
    return done[best_observed([t.done_rate() for _, t in done], [t.trials or 0 for _, t in done])][1]


def per_view_rates(per_view: Iterable[ViewCount]) -> tuple[np.ndarray, np.ndarray]:
    """Views (n, 2) and success rates (n,) of per-view results; a view measured twice is pooled."""
    pooled: dict[tuple[float, float], list[int]] = {}
    for row in per_view:
        if row.trials <= 0:
            continue
        acc = pooled.setdefault(row.view, [0, 0])
        acc[0] += row.successes
        acc[1] += row.trials
    views = np.array(list(pooled), dtype=float).reshape(-1, 2)
    rates = np.array([s / n for s, n in pooled.values()], dtype=float)
    return views, rates


def snapshot_arrays(snap: Record) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(grid_h, grid_v, mean, std) with mean/std shaped (n_v, n_h); None when the snapshot is malformed."""
    try:
        gh = np.asarray(snap["grid_h"], dtype=float)
        gv = np.asarray(snap["grid_v"], dtype=float)
        mean = np.asarray(snap["mean"], dtype=float)
        std = np.asarray(snap["std"], dtype=float)
    except (KeyError, TypeError, ValueError):
        return None
    n = gh.size * gv.size
    if gh.ndim != 1 or gv.ndim != 1 or gh.size < 2 or gv.size < 2 or mean.size != n or std.size != n:
        return None
    return gh, gv, mean.reshape(gv.size, gh.size), std.reshape(gv.size, gh.size)


def strategy_colours(strategies: Sequence[StrategyResult]) -> list[str]:
    """One colour per strategy: its own (:data:`STRATEGY_COLOURS`: vantage red, random blue, …); a repeat
    or a strategy from a plugin gets a spare colour."""
    used: list[str] = []
    for strat in strategies:
        colour = STRATEGY_COLOURS.get(strat.strategy)
        if colour is None or colour in used:
            free = [c for c in SPARE_COLOURS if c not in used]
            colour = free[0] if free else SPARE_COLOURS[len(used) % len(SPARE_COLOURS)]
        used.append(colour)
    return used


def panel_figure(n_panels: int, ncols: int, panel: tuple[float, float] = (PANEL_W, PANEL_H)) -> tuple[Figure, list]:
    """A constrained-layout figure with ``n_panels`` axes on a grid of ``ncols`` columns (spares hidden)."""
    ncols = max(1, min(ncols, n_panels))
    nrows = max(1, math.ceil(n_panels / ncols))
    fig = Figure(figsize=(panel[0] * ncols, panel[1] * nrows), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel())
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig, axes[:n_panels]


def save_figure(fig: Figure, path: PathLike) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically and release its artists."""
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=DPI, format="png")
    finally:
        fig.clear()
    return Path(path)


def theta_axes(ax: Axes, title: str, ylabel: bool = True) -> None:
    """Frame Θ on (h, v) axes in degrees, overhead (v = −45) at the top, equal degrees on both axes."""
    ax.set_xlim(H_RANGE[0] - 8, H_RANGE[1] + 8)
    ax.set_ylim(V_RANGE[1] + 7, V_RANGE[0] - 7)
    ax.set_aspect("equal")
    ax.set_xticks(range(-90, 91, 30))
    ax.set_yticks(range(-45, 46, 15))
    ax.set_xlabel(H_LABEL)
    if ylabel:
        ax.set_ylabel(V_LABEL)
    ax.set_title(title, fontsize=11)
    corner, width, height = (H_RANGE[0], V_RANGE[0]), H_RANGE[1] - H_RANGE[0], V_RANGE[1] - V_RANGE[0]
    ax.add_patch(Rectangle(corner, width, height, fill=False, edgecolor="0.6", lw=0.8, ls="--", zorder=0.5))
    ax.tick_params(labelsize=9)


def mark_default(ax: Axes, xy: tuple[float, float] = (0.0, 0.0), size: float = 130) -> None:
    """The default camera θ = (0, 0) as a hollow square, white-on-black so it shows on any colour."""
    ax.scatter(*xy, marker="s", s=size, facecolors="none", edgecolors="white", linewidths=3.2, zorder=6)
    ax.scatter(*xy, marker="s", s=size, facecolors="none", edgecolors="black", linewidths=1.4, zorder=6)


def mark_best(ax: Axes, views: Sequence[tuple[float, float]], rate: float | None, size: float = 300) -> None:
    """The best trial's view(s) as a star filled with its success colour, ringed gold on black."""
    if not views:
        return
    hs, vs = zip(*views, strict=True)
    face = colormaps[RATE_CMAP](float(rate)) if rate is not None else "gold"
    ax.scatter(hs, vs, marker="*", s=size * 1.6, c="gold", edgecolors="black", linewidths=0.8, zorder=7)
    ax.scatter(hs, vs, marker="*", s=size * 0.55, facecolors=[face], edgecolors="black", linewidths=0.5, zorder=7)


def colourbar(fig: Figure, axes: Sequence[Axes], mappable: ScalarMappable, label: str, bottom: bool = False) -> None:
    """One colourbar for ``axes``: at the right, or below them (``bottom``) for a column of panels."""
    where = {"location": "bottom", "shrink": 0.7, "aspect": 35} if bottom else {"shrink": 0.85, "aspect": 25}
    fig.colorbar(mappable, ax=list(axes), pad=0.02, **where).set_label(label)


def rate_colourbar(fig: Figure, axes: Sequence[Axes], label: str = RATE_LABEL, bottom: bool = False) -> None:
    colourbar(fig, axes, ScalarMappable(Normalize(0.0, 1.0), RATE_CMAP), label, bottom)


def legend_key(label: str, marker: str, **style: Any) -> Line2D:
    """A legend entry: one marker, no line."""
    return Line2D([], [], linestyle="", marker=marker, label=label, **style)


def empty_panel(ax: Axes, text: str, y: float) -> None:
    """Say why a panel is empty, at height ``y`` (data units, clear of the default-view square)."""
    ax.text(0, y, text, ha="center", va="center", fontsize=10, color="0.35", zorder=8)
