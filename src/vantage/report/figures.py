"""The report's figures: success over Θ, BO progression, convergence and the GP posterior per round.

Each function takes the typed results of :mod:`vantage.pipeline.run_results` (per-view counts, trials,
strategies; GP snapshots as their plain dicts) and writes one PNG through
:func:`vantage.fileio.atomic_path`, so a reader never sees half an image.
Figures are built on :class:`matplotlib.figure.Figure` directly (Agg canvas, no pyplot), so nothing
here touches matplotlib's global figure manager.

Orientation is the same everywhere: h grows to the right (+h swings the camera towards the robot's
left) and the overhead end of v (−45) is at the top. Success rates are coloured on one fixed 0–1 scale.
"""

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
from matplotlib.ticker import MaxNLocator
from matplotlib.tri import Triangulation

from vantage.fileio import atomic_path
from vantage.optim.selection import best_observed
from vantage.optim.strategies import known_strategy
from vantage.pipeline.run_results import StrategyResult, TrialResult, ViewCount
from vantage.viewpoints import H_RANGE, V_RANGE

DPI = 120
RATE_CMAP = "viridis"
STD_CMAP = "magma"
# keywords rather than one shared Normalize: a module-level norm would link the colourbars of every figure
_RATE_SCALE = MappingProxyType({"cmap": RATE_CMAP, "vmin": 0.0, "vmax": 1.0})
H_LABEL = "h (°)"
V_LABEL = "v (°), −45 = overhead at top"
RATE_LABEL = "success rate"
_PANEL_W, _PANEL_H = 5.4, 3.1  # inches of one (h, v) panel with its labels
_SPARE_COLOURS = ("tab:orange", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")

Record = Mapping[str, Any]
PathLike = str | os.PathLike[str]
T = TypeVar("T")


# --------------------------------------------------------------------------- data helpers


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
    """One colour per strategy: its registered colour (vantage red, random blue, …); repeats get spare colours."""
    used: list[str] = []
    for strat in strategies:
        known = known_strategy(strat.strategy)
        colour = known.colour if known is not None else None
        if colour is None or colour in used:
            free = [c for c in _SPARE_COLOURS if c not in used]
            colour = free[0] if free else _SPARE_COLOURS[len(used) % len(_SPARE_COLOURS)]
        used.append(colour)
    return used


# --------------------------------------------------------------------------- drawing helpers


def _figure(n_panels: int, ncols: int, panel: tuple[float, float] = (_PANEL_W, _PANEL_H)) -> tuple[Figure, list]:
    """A constrained-layout figure with ``n_panels`` axes on a grid of ``ncols`` columns (spares hidden)."""
    ncols = max(1, min(ncols, n_panels))
    nrows = max(1, math.ceil(n_panels / ncols))
    fig = Figure(figsize=(panel[0] * ncols, panel[1] * nrows), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel())
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig, axes[:n_panels]


def _save(fig: Figure, path: PathLike) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically and release its artists."""
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=DPI, format="png")
    finally:
        fig.clear()
    return Path(path)


def _theta_axes(ax: Axes, title: str, ylabel: bool = True) -> None:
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


def _mark_default(ax: Axes, xy: tuple[float, float] = (0.0, 0.0), size: float = 130) -> None:
    """The default camera θ = (0, 0) as a hollow square, white-on-black so it shows on any colour."""
    ax.scatter(*xy, marker="s", s=size, facecolors="none", edgecolors="white", linewidths=3.2, zorder=6)
    ax.scatter(*xy, marker="s", s=size, facecolors="none", edgecolors="black", linewidths=1.4, zorder=6)


def _mark_best(ax: Axes, views: Sequence[tuple[float, float]], rate: float | None, size: float = 300) -> None:
    """The best trial's view(s) as a star filled with its success colour, ringed gold on black."""
    if not views:
        return
    hs, vs = zip(*views, strict=True)
    face = colormaps[RATE_CMAP](float(rate)) if rate is not None else "gold"
    ax.scatter(hs, vs, marker="*", s=size * 1.6, c="gold", edgecolors="black", linewidths=0.8, zorder=7)
    ax.scatter(hs, vs, marker="*", s=size * 0.55, facecolors=[face], edgecolors="black", linewidths=0.5, zorder=7)


def _colourbar(fig: Figure, axes: Sequence[Axes], mappable: ScalarMappable, label: str, bottom: bool = False) -> None:
    """One colourbar for ``axes``: at the right, or below them (``bottom``) for a column of panels."""
    where = {"location": "bottom", "shrink": 0.7, "aspect": 35} if bottom else {"shrink": 0.85, "aspect": 25}
    fig.colorbar(mappable, ax=list(axes), pad=0.02, **where).set_label(label)


def _rate_colourbar(fig: Figure, axes: Sequence[Axes], label: str = RATE_LABEL, bottom: bool = False) -> None:
    _colourbar(fig, axes, ScalarMappable(Normalize(0.0, 1.0), RATE_CMAP), label, bottom)


def _key(label: str, marker: str, **style: Any) -> Line2D:
    """A legend entry: one marker, no line."""
    return Line2D([], [], linestyle="", marker=marker, label=label, **style)


def _empty(ax: Axes, text: str, y: float) -> None:
    """Say why a panel is empty, at height ``y`` (data units, clear of the default-view square)."""
    ax.text(0, y, text, ha="center", va="center", fontsize=10, color="0.35", zorder=8)


# --------------------------------------------------------------------------- success map (Fig. 3)


_HEMISPHERE_KEY = (
    "Each panel: the quarter-sphere of camera directions seen from the front, centred on the default view (square);\n"
    "distance from the centre = angle from it. Top: overhead (v −45); lower edge: level with the table (v +45); "
    "sides: h ±90."
)
_E0 = math.radians(45.0)  # elevation of the default camera's direction: elevation = 45° − v


def hemisphere_xy(h: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project camera directions onto the page: azimuthal equidistant, centred on the default view.

    The camera direction of θ has azimuth h and elevation 45° − v (v = −45 overhead, +45 level).
    The distance from the centre is the angle from θ = (0, 0) in degrees; overhead is at the top and
    +h to the right, like the (h, v) maps. All views of one overhead point land on one point.
    """
    hr = np.radians(np.asarray(h, dtype=float))
    er = np.radians(45.0 - np.asarray(v, dtype=float))
    fwd, left, up = np.cos(er) * np.cos(hr), np.cos(er) * np.sin(hr), np.sin(er)
    cos_rho = np.clip(fwd * math.cos(_E0) + up * math.sin(_E0), -1.0, 1.0)
    rho = np.degrees(np.arccos(cos_rho))
    east, north = left, -fwd * math.sin(_E0) + up * math.cos(_E0)
    norm = np.hypot(east, north)
    scale = np.divide(rho, norm, out=np.zeros_like(rho), where=norm > 1e-12)
    return east * scale, north * scale


def _theta_outline(n: int = 90) -> tuple[np.ndarray, np.ndarray]:
    """The boundary of Θ on the hemisphere map (closed)."""
    hs = np.linspace(*H_RANGE, n)
    vs = np.linspace(*V_RANGE, n)
    h = np.concatenate([hs, np.full(n, H_RANGE[1]), hs[::-1], np.full(n, H_RANGE[0])])
    v = np.concatenate([np.full(n, V_RANGE[1]), vs[::-1], np.full(n, V_RANGE[0]), vs])
    return hemisphere_xy(h, v)


def _hemisphere_frame(ax: Axes, title: str) -> None:
    """Outline of Θ, light grey where nothing was measured, graticule of h and v every 30° / 15°, labels."""
    ox, oy = _theta_outline()
    ax.fill(ox, oy, color="0.9", zorder=0)
    for h in range(-60, 61, 30):
        x, y = hemisphere_xy(np.full(50, h), np.linspace(*V_RANGE, 50))
        ax.plot(x, y, color="white", linewidth=0.6, alpha=0.8, zorder=3)
    for v in range(-30, 31, 15):
        x, y = hemisphere_xy(np.linspace(*H_RANGE, 90), np.full(90, v))
        ax.plot(x, y, color="white", linewidth=0.6, alpha=0.8, zorder=3)
    ax.plot(ox, oy, color="0.25", linewidth=1.0, zorder=4)
    label = {"fontsize": 8, "color": "0.3"}
    for h in range(-90, 91, 30):  # h along the lower edge (level with the table); the corners sit a bit out
        x, y = hemisphere_xy(np.array([h]), np.array([V_RANGE[1]]))
        dx = 4 * np.sign(h) if abs(h) == 90 else 0
        ax.text(x[0] + dx, y[0] - 4, f"h {h:+d}" if h else "h 0", ha="center", va="top", **label)
    for v in (0, 15, 30):  # v along the h = −90 edge (higher rows would crowd the overhead label)
        x, y = hemisphere_xy(np.array([H_RANGE[0]]), np.array([v]))
        ax.text(x[0] - 3, y[0], f"v {v:+d}" if v else "v 0", ha="right", va="center", **label)
    x, y = hemisphere_xy(np.array([0.0]), np.array([V_RANGE[0]]))
    ax.text(x[0], y[0] + 3, "overhead (v −45)", ha="center", va="bottom", **label)
    ax.set_xlim(-118, 104)
    ax.set_ylim(-60, 56)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title, fontsize=11)


def _spans_plane(xy: np.ndarray) -> bool:
    return len(xy) >= 3 and np.linalg.matrix_rank(xy - xy.mean(axis=0), tol=1e-6) == 2


def _draw_success(ax: Axes, per_view: Sequence[ViewCount], title: str) -> None:
    views, rates = per_view_rates(per_view)
    _hemisphere_frame(ax, title)
    if not len(views):
        _empty(ax, "no per-view results", 20)
        return
    x, y = hemisphere_xy(views[:, 0], views[:, 1])
    # views that land on one point (every h at v = −45 is overhead) are pooled for the interpolation
    points, which = np.unique(np.round(np.column_stack([x, y]), 6), axis=0, return_inverse=True)
    which = which.ravel()
    if _spans_plane(points):
        z = np.bincount(which, weights=rates) / np.bincount(which)
        tri = Triangulation(points[:, 0], points[:, 1])
        # the top level sits just above 1 so that a view with every rollout successful is filled too
        levels = np.append(np.linspace(0, 1, 21)[:-1], 1 + 1e-9)
        ax.tricontourf(tri, z, levels=levels, **_RATE_SCALE, zorder=1)
    ax.scatter(x, y, c=rates, **_RATE_SCALE, s=26, edgecolors="black", linewidths=0.6, zorder=5)
    mean = float(rates.mean())
    ax.text(
        0.99,
        0.02,
        f"mean over {len(rates)} view{'s' * (len(rates) != 1)}: {100 * mean:.1f}%",
        transform=ax.transAxes,
        ha="right",
        va="bottom",
        fontsize=8,
    )
    _mark_default(ax)  # the projection is centred on the default view


def success_map(
    per_view_by_policy: Mapping[str, Sequence[ViewCount]], path: PathLike, title: str | None = None
) -> Path:
    """Fig. 3: success over Θ on the viewing hemisphere, one panel per policy, one shared 0–1 scale.

    ``per_view_by_policy`` maps a panel label to that policy's per-view counts. Colour between views is
    linear interpolation on the projected points; dots are the measured views; the square is the default view (0, 0).
    """
    labels = list(per_view_by_policy) or ["(no policy)"]
    fig, axes = _figure(len(labels), 2, panel=(5.2, 3.3))
    for ax, label in zip(axes, labels, strict=True):
        _draw_success(ax, per_view_by_policy.get(label, []), label)
    _rate_colourbar(fig, axes)
    fig.suptitle(title or "Success rate over Θ", fontsize=12)
    fig.supxlabel(_HEMISPHERE_KEY, fontsize=8, color="0.3")
    return _save(fig, path)


# --------------------------------------------------------------------------- BO progression (Fig. 6)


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
    handles = [_key(f"round {r}", "o", markersize=math.sqrt(sizes[r]), **grey) for r in rounds] + list(extra)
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
    _theta_axes(ax, title, ylabel=ylabel)
    _mark_default(ax)
    if not trials:
        _empty(ax, "no trials yet", -22)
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
            ax.scatter(hs, vs, c=[rate] * len(hs), **_RATE_SCALE, s=size, edgecolors="black", linewidths=0.6, zorder=4)
        else:
            marker = "x" if trial.state == "failed" else "o"
            kw = {"c": "0.45"} if marker == "x" else {"facecolors": "none", "edgecolors": "0.45"}
            ax.scatter(hs, vs, marker=marker, s=size, linewidths=1.0, zorder=4, **kw)
    states = {t.state for t in trials}
    if "failed" in states:
        extra.append(_key("failed", "x", color="0.45"))
    if "pending" in states:
        extra.append(_key("pending", "o", markerfacecolor="none", color="0.45"))
    best = best if best is not None else best_trial(trials)
    if best is not None:
        _mark_best(ax, best.views, best.done_rate())
        extra.append(
            _key("best", "*", markersize=12, markerfacecolor="0.75", markeredgecolor="gold", markeredgewidth=1.5)
        )
    extra.append(_key("default (0, 0)", "s", markersize=8, markerfacecolor="none", markeredgecolor="black"))
    _size_legend(ax, sizes, extra)


def bo_progression(trials: Sequence[TrialResult], path: PathLike, title: str, best: TrialResult | None = None) -> Path:
    """Fig. 6 for one strategy: each evaluated view coloured by success, sized by round, best as a star.

    A VR trial (one fine-tune on several views) draws all its views in the trial's colour.
    ``best`` defaults to the done trial with the highest rate.
    """
    fig, (ax,) = _figure(1, 1)
    _draw_progression(ax, trials, title, best, ylabel=True)
    _rate_colourbar(fig, [ax])
    return _save(fig, path)


def bo_progression_grid(strategies: Sequence[StrategyResult], path: PathLike, title: str | None = None) -> Path:
    """Fig. 6 for every strategy, one panel each (its trials, its best trial starred)."""
    strategies = list(strategies) or [StrategyResult(name="(no strategies)")]
    fig, axes = _figure(len(strategies), 2, panel=(_PANEL_W, _PANEL_H + 0.55))
    for i, (ax, strat) in enumerate(zip(axes, strategies, strict=True)):
        n_views = max((len(t.views) for t in strat.trials), default=1)
        label = strat.name + (f" ({n_views} views per fine-tune)" if n_views > 1 else "")
        _draw_progression(ax, strat.trials, label, strat.best, ylabel=i % 2 == 0)
    _rate_colourbar(fig, axes)
    default = "Views evaluated: colour = success, size = round"
    if len(strategies) > 1:
        default = "Views evaluated per strategy: colour = success rate, size = round"
    fig.suptitle(title or default, fontsize=12)
    return _save(fig, path)


# --------------------------------------------------------------------------- convergence (Fig. 7)


def convergence(strategies: Sequence[StrategyResult], path: PathLike, base_rate: float | None = None) -> Path:
    """Fig. 7: best success rate so far against completed fine-tunes, one step line per strategy.

    Markers sit where a strategy's best improves (and at its last fine-tune).
    ``base_rate`` (π0's rate) is drawn dashed.
    """
    fig, (ax,) = _figure(1, 1, panel=(6.4, 3.8))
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
    return _save(fig, path)


# --------------------------------------------------------------------------- GP posterior per round


def _rounds_to_show(snapshots: Sequence[T], max_rows: int) -> list[T]:
    """At most ``max_rows`` snapshots, evenly spread, always with the first and the last."""
    if len(snapshots) <= max_rows:
        return list(snapshots)
    picks = np.unique(np.linspace(0, len(snapshots) - 1, max_rows).round().astype(int))
    return [snapshots[i] for i in picks]


def _overlay(ax: Axes, trials: Sequence[TrialResult], rnd: int, coloured: bool) -> None:
    """Views observed before round ``rnd`` (dots) and the views proposed in it (open circles)."""
    seen = [t for t in trials if (t.round or 0) < rnd and t.done_rate() is not None]
    views = [v for t in seen for v in t.searched]
    if views:
        hs, vs = zip(*views, strict=True)
        rates = [t.done_rate() for t in seen for _ in t.searched]
        if coloured:
            ax.scatter(hs, vs, c=rates, **_RATE_SCALE, s=30, edgecolors="white", linewidths=0.9, zorder=4)
        else:
            ax.scatter(hs, vs, c="white", s=16, edgecolors="black", linewidths=0.6, zorder=4)
    proposed = [v for t in trials if (t.round or 0) == rnd for v in t.searched]
    if proposed:
        hs, vs = zip(*proposed, strict=True)
        ax.scatter(hs, vs, marker="o", s=55, facecolors="none", edgecolors="white", linewidths=2.2, zorder=5)
        ax.scatter(hs, vs, marker="o", s=55, facecolors="none", edgecolors="tab:red", linewidths=1.1, zorder=5)


def _hyper_text(snap: Record) -> str:
    hyper = snap.get("hyperparameters") or {}
    parts = []
    ls = hyper.get("lengthscale_deg")
    if isinstance(ls, Sequence) and len(ls) == 2:
        parts.append(f"ℓ = {float(ls[0]):.0f}°, {float(ls[1]):.0f}°")
    reach = hyper.get("reach_deg")  # the composite model: how far a fine-tune's effect carries
    if isinstance(reach, Sequence) and len(reach) == 2:
        parts.append(f"reach ℓ = {float(reach[0]):.0f}°, {float(reach[1]):.0f}°")
    if snap.get("acq_value") is not None:
        parts.append(f"acquisition {float(snap['acq_value']):.3g}")
    return ", ".join(parts)


def gp_rounds(
    snapshots: Sequence[Record],
    trials: Sequence[TrialResult],
    path: PathLike,
    title: str | None = None,
    max_rows: int = 6,
) -> Path:
    """GP posterior mean and std over (h, v), one row per BO round, with the views seen so far.

    The snapshot of round r is the GP fitted before round r's suggestions: dots are the views observed
    in earlier rounds (coloured by their measured rate on the mean panel), red circles the views
    proposed in round r. Mean uses the fixed 0–1 success scale; std one scale shared by all rounds.
    Malformed snapshots are skipped; at most ``max_rows`` rounds are drawn.
    """
    usable = [(s, a) for s in snapshots if (a := snapshot_arrays(s)) is not None]
    shown = _rounds_to_show(usable, max_rows)
    fig, axes = _figure(max(1, 2 * len(shown)), 2, panel=(_PANEL_W, _PANEL_H - 0.15))
    if not shown:
        _theta_axes(axes[0], "no usable GP snapshots")
        return _save(fig, path)
    std_top = max(float(np.nanmax(a[3])) for _, a in shown)
    std_top = std_top if math.isfinite(std_top) and std_top > 0 else 1.0
    std_norm = Normalize(0.0, std_top)
    for row, (snap, (gh, gv, mean, std)) in enumerate(shown):
        rnd = int(snap.get("round") or 0)
        ax_m, ax_s = axes[2 * row], axes[2 * row + 1]
        head = f"round {rnd}: mean, {snap.get('n_obs', '?')} obs."
        _theta_axes(ax_m, head, ylabel=True)
        _theta_axes(ax_s, f"round {rnd}: std" + (f"  ({h})" if (h := _hyper_text(snap)) else ""), ylabel=False)
        ax_m.pcolormesh(gh, gv, mean, shading="gouraud", **_RATE_SCALE, zorder=1)
        ax_s.pcolormesh(gh, gv, std, shading="gouraud", cmap=STD_CMAP, norm=std_norm, zorder=1)
        for ax, coloured in ((ax_m, True), (ax_s, False)):
            _overlay(ax, trials, rnd, coloured)
            _mark_default(ax, size=90)
    _rate_colourbar(fig, axes[0::2], label="posterior mean of success", bottom=True)
    _colourbar(fig, axes[1::2], ScalarMappable(std_norm, STD_CMAP), "posterior std of success", bottom=True)
    fig.suptitle(
        title or "GP posterior per round (dots: observed before the round, red circles: proposed in it)", fontsize=11
    )
    return _save(fig, path)
