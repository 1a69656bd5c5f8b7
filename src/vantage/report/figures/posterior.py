"""The GP posterior per round: its mean and standard deviation over Θ before each round's suggestions."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize

from vantage.pipeline.run_results import TrialResult
from vantage.report.figures.common import (
    PANEL_H,
    PANEL_W,
    RATE_SCALE,
    STD_CMAP,
    PathLike,
    Record,
    T,
    colourbar,
    mark_default,
    panel_figure,
    rate_colourbar,
    save_figure,
    snapshot_arrays,
    theta_axes,
)


def rounds_to_show(snapshots: Sequence[T], max_rows: int) -> list[T]:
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
            ax.scatter(hs, vs, c=rates, **RATE_SCALE, s=30, edgecolors="white", linewidths=0.9, zorder=4)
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
    shown = rounds_to_show(usable, max_rows)
    fig, axes = panel_figure(max(1, 2 * len(shown)), 2, panel=(PANEL_W, PANEL_H - 0.15))
    if not shown:
        theta_axes(axes[0], "no usable GP snapshots")
        return save_figure(fig, path)
    std_top = max(float(np.nanmax(a[3])) for _, a in shown)
    std_top = std_top if math.isfinite(std_top) and std_top > 0 else 1.0
    std_norm = Normalize(0.0, std_top)
    for row, (snap, (gh, gv, mean, std)) in enumerate(shown):
        rnd = int(snap.get("round") or 0)
        ax_m, ax_s = axes[2 * row], axes[2 * row + 1]
        head = f"round {rnd}: mean, {snap.get('n_obs', '?')} obs."
        theta_axes(ax_m, head, ylabel=True)
        theta_axes(ax_s, f"round {rnd}: std" + (f"  ({h})" if (h := _hyper_text(snap)) else ""), ylabel=False)
        ax_m.pcolormesh(gh, gv, mean, shading="gouraud", **RATE_SCALE, zorder=1)
        ax_s.pcolormesh(gh, gv, std, shading="gouraud", cmap=STD_CMAP, norm=std_norm, zorder=1)
        for ax, coloured in ((ax_m, True), (ax_s, False)):
            _overlay(ax, trials, rnd, coloured)
            mark_default(ax, size=90)
    rate_colourbar(fig, axes[0::2], label="posterior mean of success", bottom=True)
    colourbar(fig, axes[1::2], ScalarMappable(std_norm, STD_CMAP), "posterior std of success", bottom=True)
    fig.suptitle(
        title or "GP posterior per round (dots: observed before the round, red circles: proposed in it)", fontsize=11
    )
    return save_figure(fig, path)
