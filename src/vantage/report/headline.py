"""The report's answer, first: which selection did best over Θ against π0, by how much, and whether the
run establishes it — one sentence with the numbers and their intervals, from the paired differences
that every selection's final evaluation carries (:mod:`vantage.pipeline.results`)."""

from __future__ import annotations

from dataclasses import dataclass

from vantage.pipeline.run_results import Difference, RunResults, StrategyResult

#: the two-sided level at which a paired difference is called established
ALPHA = 0.05


@dataclass(frozen=True)
class Headline:
    """The best selection over Θ, and its paired difference from π0 there."""

    winner: StrategyResult
    difference: Difference
    sentence: str


def _percent(value: float | None) -> str:
    return "?" if value is None else f"{100 * value:.1f}"


def _design(results: RunResults) -> str:
    """How the final evaluation was drawn, in words: views × rollouts, held-out or not, the scene design."""
    ev = results.evaluation
    held = "held-out scenes" if ev.final_seed is not None and ev.final_seed != ev.seed else "the search's own scenes"
    scenes = "a scene per view and rollout" if ev.scenes == "per_view" else "scenes shared across views"
    return f"{len(ev.final_views)} views × {ev.final_rollouts} rollouts on {held}, {scenes}"


def headline(results: RunResults) -> Headline | None:
    """The selection with the highest final success over Θ that has a paired difference from π0; None
    when the run has none (no final evaluation yet, or results written before paired differences)."""
    base = results.base.final
    candidates = [s for s in results.strategies if s.final and s.final.views and s.final.vs_base
                  and s.final.vs_base.views and s.final.views.rate() is not None]  # fmt: skip
    if base is None or base.views is None or not candidates:
        return None
    winner = max(candidates, key=lambda s: (s.final.views.rate(), -results.strategies.index(s)))
    diff = winner.final.vs_base.views
    mine, theirs = winner.final.views, base.views
    p = diff.p_value
    verdict = (
        f"a difference this run establishes (p = {p:.2g})"
        if p is not None and p < ALPHA
        else f"not a difference this run can establish (p = {p:.2g})"
        if p is not None
        else "without a test"
    )
    sentence = (
        f"Over Θ ({_design(results)}), {winner.name} reached {_percent(mine.rate())}% "
        f"[{_percent(mine.low)}, {_percent(mine.high)}] against π0's {_percent(theirs.rate())}% "
        f"[{_percent(theirs.low)}, {_percent(theirs.high)}]: {100 * (diff.mean or 0):+.1f} points "
        f"[{100 * (diff.low or 0):+.1f}, {100 * (diff.high or 0):+.1f}] paired, {verdict}."
    )
    return Headline(winner, diff, sentence)


def repeat_commands(results: RunResults) -> list[str]:
    """The commands that repeat the study on the user's own task (a copy of its config) or rig."""
    name = results.name or "study"
    return [
        f"vantage run {name}.yaml --out runs/{name}   # this study's config (its `config` in results.json), "
        "with your task, policy and demonstrations",
        f"vantage run {name}.yaml --out runs/{name} --resume   # after a stop: only the unfinished work",
        "vantage study create --store rig.db --task Lift …   # a real rig: ask/tell (docs/real-robots.md)",
    ]
