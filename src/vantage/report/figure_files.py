"""The report's figure files: which PNGs a run's results have data for, their names and captions.

:func:`write_figures` draws each with :mod:`vantage.report.figures` into the report folder and returns
what the page shows for it (file, heading, caption), in page order.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import vantage.report.figures as figures
from vantage.pipeline.run_results import RunResults, StrategyResult
from vantage.report.headline import headline
from vantage.report.notes import success_panels, usable_snapshots
from vantage.report.tables import cell_mean

SUCCESS_MAP = "success_map.png"
HEADLINE_MAP = "headline_map.png"
PROGRESSION = "bo_progression.png"
CONVERGENCE = "convergence.png"


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40] or "strategy"


def _base_rate(results: RunResults) -> float | None:
    return cell_mean(results.base.final.views) if results.base.final else None


class FigureEntry(NamedTuple):
    """A written figure: its file name beside report.html, a heading and a one-line caption."""

    file: str
    heading: str
    caption: str


_CAPTIONS = {
    HEADLINE_MAP: (
        "π0 and the best selection over Θ",
        "Success over the final views of π0 and of the selection the first sentence names, side by side.",
    ),
    SUCCESS_MAP: (
        "Success over Θ",
        "Success rate over the final views on the viewing hemisphere (centre: default view, top: overhead), "
        "per policy; dots are the measured views, colour between them is interpolated.",
    ),
    PROGRESSION: (
        "Views evaluated",
        "Every fine-tune's view(s), coloured by success on the evaluation views and sized by round; "
        "star: best trial, square: default view (0, 0).",
    ),
    CONVERGENCE: (
        "Convergence",
        "Best success rate so far against completed fine-tunes; dashed: base π0 on the final views.",
    ),
}
_GP_CAPTION = (
    "GP posterior mean and std of success per round (fitted before the round's suggestions); "
    "dots: views observed before it, red circles: views proposed in it."
)


def _gp_file_names(strategies: Sequence[StrategyResult]) -> list[str]:
    """One distinct, file-system-safe ``gp_rounds_<name>.png`` per strategy."""
    used: set[str] = set()
    names = []
    for strat in strategies:
        slug = _slug(strat.name)
        while slug in used:
            slug += "-x"
        used.add(slug)
        names.append(f"gp_rounds_{slug}.png")
    return names


def write_figures(results: RunResults, out_dir: Path) -> list[FigureEntry]:
    """Write the report's PNGs into ``out_dir``, only those the results have data for."""
    out: list[FigureEntry] = []
    strategies = results.strategies
    if (found := headline(results)) is not None and len(pair := success_panels(results, only=[found.winner])) == 2:
        figures.success_map(pair, out_dir / HEADLINE_MAP, title=f"π0 and {found.winner.name} over Θ")
        out.append(FigureEntry(HEADLINE_MAP, *_CAPTIONS[HEADLINE_MAP]))
    if panels := success_panels(results):
        figures.success_map(panels, out_dir / SUCCESS_MAP)
        out.append(FigureEntry(SUCCESS_MAP, *_CAPTIONS[SUCCESS_MAP]))
    if strategies:
        figures.bo_progression_grid(strategies, out_dir / PROGRESSION)
        out.append(FigureEntry(PROGRESSION, *_CAPTIONS[PROGRESSION]))
        figures.convergence(strategies, out_dir / CONVERGENCE, base_rate=_base_rate(results))
        out.append(FigureEntry(CONVERGENCE, *_CAPTIONS[CONVERGENCE]))
    for strat, name in zip(strategies, _gp_file_names(strategies), strict=True):
        if snaps := usable_snapshots(strat):
            label = strat.name
            figures.gp_rounds(snaps, strat.trials, out_dir / name, title=f"{label}: GP posterior per round")
            out.append(FigureEntry(name, f"GP rounds: {label}", _GP_CAPTION))
    return out
