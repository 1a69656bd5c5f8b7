"""Offline replays: a strategy asks, a landscape answers, with binomial noise, and no fine-tune is run.

:func:`ask_and_tell` is the one ask/tell loop every replay uses; :func:`best_so_far` scores a replay
by the true success of the best-*observed* view after each evaluation (the paper's final selection);
:func:`replay_arms` runs named strategies over seeds on a landscape and summarizes their curves.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

import numpy as np

from vantage.optim.observations import ViewResult
from vantage.optim.strategies import Strategy, StrategyConfig, make_strategy, preset_config
from vantage.viewpoints import Viewpoint

#: successes, trials and (optionally) the counts per objective view of one evaluation of ``view``
Answer = Callable[[Viewpoint], tuple[int, int, Sequence[ViewResult]]]
Surface = Callable[[float, float], float]

#: the arms a replay compares, by name: each a strategy config for (seed, budget, q)
ARMS: dict[str, Callable[[int, int, int], StrategyConfig]] = {
    "vantage": lambda seed, budget, q: preset_config("vantage", seed=seed, q=q),
    "vantage-paper": lambda seed, budget, q: preset_config("paper", seed=seed, q=q),
    "random": lambda seed, budget, q: StrategyConfig(strategy="random", seed=seed, q=q),
    "grid": lambda seed, budget, q: StrategyConfig(strategy="grid", seed=seed, q=q, budget=budget),
}


def ask_and_tell(strategy: Strategy, answer: Answer, budget: int, q: int) -> Iterator[tuple[Viewpoint, bool]]:
    """Ask batches of up to ``q`` views and tell each its ``answer`` until ``budget`` views are told (or
    the strategy has no more); yields each told view and whether it closed its batch."""
    told = 0
    while told < budget:
        batch = strategy.ask(min(q, budget - told))
        if not batch:
            return
        for i, view in enumerate(batch):
            successes, trials, per_view = answer(view)
            strategy.tell(view, successes, trials, per_view)
            told += 1
            yield view, i == len(batch) - 1


def binomial_answer(surface: Surface, trials: int, rng: np.random.Generator) -> Answer:
    """Answers of Binomial(``trials``, f(view)) successes, drawn from ``rng`` in the order asked."""
    return lambda view: (int(rng.binomial(trials, surface(view.h, view.v))), trials, ())


def best_so_far(surface: Surface, config: StrategyConfig, budget: int, trials: int, seed: int) -> list[float]:
    """True success of the best-observed view after each of ``budget`` evaluations, each a
    Binomial(``trials``, f(view)) draw seeded by ``seed`` (ties keep the earlier view)."""
    strategy = make_strategy(config)
    curve: list[float] = []
    best_rate, best_true = -1.0, 0.0
    for view, _ in ask_and_tell(strategy, binomial_answer(surface, trials, np.random.default_rng([seed, 7])), budget,
                                config.q):  # fmt: skip
        observed = strategy.observations[-1]
        if observed.successes / observed.trials > best_rate:
            best_rate, best_true = observed.successes / observed.trials, surface(view.h, view.v)
        curve.append(best_true)
    return curve


def arm_config(arm: str, seed: int, budget: int, q: int, mounts: Sequence[Viewpoint] | None = None) -> StrategyConfig:
    """The strategy config of ``arm``; with ``mounts`` it searches only those views (a finite candidate set)."""
    config = ARMS[arm](seed, budget, q)
    if mounts is None:
        return config
    return StrategyConfig.model_validate({**config.model_dump(), "candidates": [v.as_list() for v in mounts]})


def summarize(curves: np.ndarray) -> dict[str, list[float]]:
    """Median and quartiles over seeds of best-so-far curves (one row per seed), to 4 decimals."""
    return {
        "median": np.median(curves, axis=0).round(4).tolist(),
        "q25": np.quantile(curves, 0.25, axis=0).round(4).tolist(),
        "q75": np.quantile(curves, 0.75, axis=0).round(4).tolist(),
    }


def evaluations_to_reach(curves: np.ndarray, target: float) -> list[int | None]:
    """Per seed, the first evaluation count whose best-so-far reaches ``target`` (None: never)."""
    out: list[int | None] = []
    for curve in curves:
        hits = np.flatnonzero(curve >= target - 1e-12)
        out.append(int(hits[0]) + 1 if hits.size else None)
    return out


def median_reach(reach: list[int | None], budget: int) -> str:
    """The median of evaluations-to-target, counting a miss as more than the budget."""
    values = sorted(r if r is not None else budget + 1 for r in reach)
    med = float(np.median(values))
    return f"> {budget}" if med > budget else f"{med:g}"


def replay_arms(
    surface: Surface, optimum: float, trials: int, arms: Sequence[str], seeds: int, budget: int, q: int,
    mounts: Sequence[Viewpoint] | None = None,
) -> dict:  # fmt: skip
    """Best-so-far curves of each arm over ``seeds`` replays, with evaluations to 95% of ``optimum``.

    Without ``mounts`` the strategies search all of Θ (a recorded landscape answers with its nearest
    view); with them they choose among those views, as ``vantage run`` does with
    ``study.optimizer.candidates``.
    """
    unknown = sorted(set(arms) - set(ARMS))
    if unknown:
        from vantage.errors import SettingError

        raise SettingError("arms", ",".join(unknown), f"not a replay arm: choose from {', '.join(ARMS)}")
    results: dict = {"optimum": optimum, "trials": trials, "mounts": mounts is not None, "arms": {}}
    for arm in arms:
        curves = np.array(
            [best_so_far(surface, arm_config(arm, s, budget, q, mounts), budget, trials, s) for s in range(seeds)]
        )
        reach = evaluations_to_reach(curves, 0.95 * optimum)
        results["arms"][arm] = {
            **summarize(curves),
            "reach_95": reach,
            "median_reach_95": median_reach(reach, budget),
            "reached": sum(r is not None for r in reach),
        }
    return results


SPACES = {False: "all of Θ, nearest recorded view", True: "the recorded views as candidate mounts"}


def replay_table(runs: Sequence[dict], checkpoints: Sequence[int]) -> str:
    """Median best-so-far at ``checkpoints`` and evaluations to 95% of the best, per space and arm."""
    head = " | ".join(f"after {k}" for k in checkpoints)
    lines = [
        f"| search over | strategy | {head} | median evaluations to 95% of best | seeds reaching it |",
        "|---|---|" + "---:|" * len(checkpoints) + "---:|---:|",
    ]
    for results in runs:
        for arm, stats in results["arms"].items():
            cells = " | ".join(f"{stats['median'][k - 1]:.3f}" for k in checkpoints)
            lines.append(
                f"| {SPACES[results['mounts']]} | {arm} | {cells} | {stats['median_reach_95']} "
                f"| {stats['reached']}/{results['seeds']} |"
            )
    return "\n".join(lines)
