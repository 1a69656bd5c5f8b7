"""Fig. 3: success over Θ drawn on the viewing hemisphere, one panel per policy."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.tri import Triangulation

from vantage.pipeline.run_results import ViewCount
from vantage.report.figures.common import (
    RATE_SCALE,
    PathLike,
    empty_panel,
    mark_default,
    panel_figure,
    per_view_rates,
    rate_colourbar,
    save_figure,
)
from vantage.viewpoints import H_RANGE, V_RANGE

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
        empty_panel(ax, "no per-view results", 20)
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
        ax.tricontourf(tri, z, levels=levels, **RATE_SCALE, zorder=1)
    ax.scatter(x, y, c=rates, **RATE_SCALE, s=26, edgecolors="black", linewidths=0.6, zorder=5)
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
    mark_default(ax)  # the projection is centred on the default view


def success_map(
    per_view_by_policy: Mapping[str, Sequence[ViewCount]], path: PathLike, title: str | None = None
) -> Path:
    """Fig. 3: success over Θ on the viewing hemisphere, one panel per policy, one shared 0–1 scale.

    ``per_view_by_policy`` maps a panel label to that policy's per-view counts. Colour between views is
    linear interpolation on the projected points; dots are the measured views; the square is the default view (0, 0).
    """
    labels = list(per_view_by_policy) or ["(no policy)"]
    fig, axes = panel_figure(len(labels), 2, panel=(5.2, 3.3))
    for ax, label in zip(axes, labels, strict=True):
        _draw_success(ax, per_view_by_policy.get(label, []), label)
    rate_colourbar(fig, axes)
    fig.suptitle(title or "Success rate over Θ", fontsize=12)
    fig.supxlabel(_HEMISPHERE_KEY, fontsize=8, color="0.3")
    return save_figure(fig, path)
