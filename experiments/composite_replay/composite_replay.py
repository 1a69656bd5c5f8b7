"""Replay scalar and composite Vantage, random and grid on per-view landscapes; score the final selection.

Each replayed study asks its views in batches of q; every fine-tune at θ is answered by one draw per
objective view, Binomial(rollouts, f(θ, φ_j)), from a per-view landscape (``per_view_landscapes.py``:
the documented synthetic ones, or a recorded landscape of format 2). The two Vantage arms see the same
counts: the scalar model their sum, the composite model each view's. After every batch each strategy
makes its final selection with its own rule (the Vantage arms: the highest posterior mean of their
model; random and grid: the best observed mean) and the score is the *true* J of the selected view.
The summary is the median over seeds after k fine-tunes and the median number of fine-tunes until the
selection reaches 95% of the landscape's best J (a seed that never does counts as more than the budget).

    .venv/bin/python experiments/composite_replay/composite_replay.py [--seeds 20] [--budget 16] \\
        [--landscapes narrow,medium,broad,flat]

Each landscape's replay is kept in ``benchmarks/results/composite_replay/`` and reused while the settings
match (delete a file to replay that landscape again); ``--only`` replays some landscapes without writing
the table, so that a run can be split over processes and assembled by the plain command.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "_shared"))
from per_view_landscapes import PerViewLandscape, RecordedPerViewLandscape, synthetic_landscapes

from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.fileio import atomic_path, write_json
from vantage.landscapes.replay import ask_and_tell
from vantage.optim.observations import ViewResult
from vantage.optim.selection import choose
from vantage.optim.strategies import StrategyConfig, make_strategy, preset_config
from vantage.viewpoints import Viewpoint

Landscape = PerViewLandscape | RecordedPerViewLandscape


#: The arms: name → (seed, budget, q) → StrategyConfig. The Vantage arms choose by their model's posterior mean.
def _vantage(model: str, kind: str) -> Callable[[int, int, int], StrategyConfig]:
    return lambda seed, budget, q: preset_config(
        "vantage", seed=seed, q=q, selection="posterior_mean", model=model, acquisition={"kind": kind}
    )


ARMS: dict[str, Callable[[int, int, int], StrategyConfig]] = {
    "vantage-scalar": _vantage("scalar", "qucb"),
    "vantage-composite": _vantage("composite", "qucb"),
    "vantage-scalar-lognei": _vantage("scalar", "qlognei"),
    "vantage-composite-lognei": _vantage("composite", "qlognei"),
    "random": lambda seed, budget, q: StrategyConfig(strategy="random", seed=seed, q=q),
    "grid": lambda seed, budget, q: StrategyConfig(strategy="grid", seed=seed, q=q, budget=budget),
}


def arm_config(arm: str, landscape: Landscape, seed: int, budget: int, q: int) -> StrategyConfig:
    """The arm's config; on a recorded landscape it searches only the recorded mounts."""
    config = ARMS[arm](seed, budget, q)
    if landscape.mounts is None:
        return config
    return StrategyConfig.model_validate({**config.model_dump(), "candidates": [v.as_list() for v in landscape.mounts]})


#: Rules also scored for the arms with a model, on the same histories (the headline is the config's own).
OTHER_RULES = ("posterior_lcb", "best_observed")


def replay_selection(landscape: Landscape, config: StrategyConfig, budget: int, seed: int) -> dict[str, list[float]]:
    """Per selection rule: true J of the strategy's selection after each batch of ``config.q`` fine-tunes.

    The config's own rule always; for a strategy with a model also :data:`OTHER_RULES`.
    """
    strategy = make_strategy(config)
    rules = [config.selection] + ([r for r in OTHER_RULES if r != config.selection] if strategy.surrogate else [])
    rng = np.random.default_rng([seed, 11])
    scores: dict[str, list[float]] = {rule: [] for rule in rules}

    def answer(view: Viewpoint) -> tuple[int, int, tuple[ViewResult, ...]]:
        per_view = tuple(ViewResult(phi, s, n) for phi, s, n in landscape.draw(view, rng))
        return sum(r.successes for r in per_view), sum(r.trials for r in per_view), per_view

    for _, batch_done in ask_and_tell(strategy, answer, budget, config.q):
        if not batch_done:
            continue
        fitted = strategy.fit_model(seed=seed) if strategy.surrogate else None  # one fit for every model rule
        for rule in rules:
            pick = choose(strategy.observations, rule, config.gp, config.model, seed=seed, fitted=fitted)
            scores[rule].append(landscape.true(strategy.observations[pick.index].view))
    return scores


#: Each landscape's finished replay, kept so that a stopped run (or one split over processes) resumes.
PARTS = RESULTS / "composite_replay"


def replay_or_reuse(landscape: Landscape, settings: dict, dry: bool) -> dict:
    """The replay of ``landscape`` under ``settings``: read back when one was kept for the same settings."""
    path = PARTS / f"{landscape.name}.json"
    if path.exists():
        kept = json.loads(path.read_text())
        if kept.get("settings") == settings:
            print(f"{landscape.name}: reusing {path.relative_to(ROOT)}", flush=True)
            return kept["result"]
    arms = settings["arms"].split(",")
    result = replay(landscape, arms, settings["seeds"], settings["budget"], settings["q"])
    if not dry:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, {"settings": settings, "result": result})
    return result


def fine_tunes_to_reach(curve: list[float], target: float, q: int, budget: int) -> int:
    """Fine-tunes until the selection's true J first reaches ``target`` (budget + 1: never)."""
    for i, score in enumerate(curve):
        if score >= target - 1e-12:
            return min((i + 1) * q, budget)
    return budget + 1


def replay(landscape: Landscape, arms: list[str], seeds: int, budget: int, q: int) -> dict:
    """Per arm: the per-seed curves (one score per batch), their median, and the fine-tunes to 95% of the best."""
    out: dict = {"landscape": landscape.describe(), "arms": {}}
    target = 0.95 * landscape.optimum
    for arm in arms:
        started = time.perf_counter()
        configs = [arm_config(arm, landscape, s, budget, q) for s in range(seeds)]
        runs = [replay_selection(landscape, config, budget, s) for s, config in enumerate(configs)]
        headline = configs[0].selection
        curves = [r[headline] for r in runs]
        reach = [fine_tunes_to_reach(c, target, q, budget) for c in curves]
        out["arms"][arm] = {
            "rule": headline,
            "curves": [[round(x, 4) for x in c] for c in curves],
            "median": np.median(np.array(curves), axis=0).round(4).tolist(),
            "reach_95": reach,
            "median_reach_95": float(np.median(reach)),
            "other_rules": {
                rule: _rule_stats([r[rule] for r in runs], curves, target, q, budget)
                for rule in runs[0]
                if rule != headline
            },
            "seconds": round(time.perf_counter() - started, 1),
        }
        print(f"{landscape.name} {arm}: median {out['arms'][arm]['median']} reach {np.median(reach):g}", flush=True)
    return out


def _rule_stats(curves: list[list[float]], headline: list[list[float]], target: float, q: int, budget: int) -> dict:
    """Another rule's median curve and reach, and per batch the seeds where it beats / loses to the headline rule."""
    a, b = np.array(curves), np.array(headline)
    reach = [fine_tunes_to_reach(c, target, q, budget) for c in curves]
    return {
        "median": np.median(a, axis=0).round(4).tolist(),
        "median_reach_95": float(np.median(reach)),
        "better": (a > b + 1e-12).sum(axis=0).tolist(),
        "worse": (a < b - 1e-12).sum(axis=0).tolist(),
    }


def rules_table(results: list[dict], q: int, budget: int) -> str:
    """Per arm with a model: the other rules' median after the last batch, and wins/losses against the headline."""
    lines = [
        f"| landscape | strategy | rule | median after {budget} | reach | seeds better / worse than posterior_mean "
        f"(summed over batches) |",
        "|---|---|---|---:|---:|---:|",
    ]
    for result in results:
        for arm, stats in result["arms"].items():
            for rule, other in stats.get("other_rules", {}).items():
                reach = other["median_reach_95"]
                shown = f"> {budget}" if reach > budget else f"{reach:g}"
                lines.append(f"| {result['landscape']['name']} | {arm} | {rule} | {other['median'][-1]:.3f} | {shown} "
                             f"| {sum(other['better'])} / {sum(other['worse'])} |")  # fmt: skip
    return "\n".join(lines)


def verdict(result: dict, budget: int) -> str:
    """Whether composite Vantage meets the bar on this landscape (≥ random and grid at 12; ≤ half random's reach)."""
    arms = result["arms"]
    if "vantage-composite" not in arms or "random" not in arms or "grid" not in arms:
        return "—"
    k = min(3, len(arms["random"]["median"])) - 1
    comp = arms["vantage-composite"]
    at_least = comp["median"][k] >= arms["random"]["median"][k] and comp["median"][k] >= arms["grid"]["median"][k]
    half = comp["median_reach_95"] <= 0.5 * arms["random"]["median_reach_95"]
    return f"{'yes' if at_least else 'no'} / {'yes' if half else 'no'}"


def table(results: list[dict], q: int, budget: int) -> str:
    """Median true J of the selection per checkpoint and median fine-tunes to 95% of the best."""
    checkpoints = list(range(q, budget + 1, q))
    head = " | ".join(f"after {k}" for k in checkpoints)
    lines = [
        f"| landscape (best J) | strategy | {head} | median fine-tunes to 95% of best |",
        "|---|---|" + "---:|" * len(checkpoints) + "---:|",
    ]
    for result in results:
        land = result["landscape"]
        for arm, stats in result["arms"].items():
            cells = " | ".join(f"{x:.3f}" for x in stats["median"])
            reach = stats["median_reach_95"]
            shown = f"> {budget}" if reach > budget else f"{reach:g}"
            lines.append(f"| {land['name']} ({land['optimum']:.3f}) | {arm} | {cells} | {shown} |")
    return "\n".join(lines)


def plot(results: list[dict], path: Path, q: int, budget: int) -> None:
    """One panel per landscape: median true J of each arm's selection against fine-tunes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.6 * len(results), 3.3))
    axes = fig.subplots(1, len(results), squeeze=False)[0]
    x = np.arange(q, budget + 1, q)
    for ax, result in zip(axes, results, strict=True):
        land = result["landscape"]
        for arm, stats in result["arms"].items():
            curves = np.array(stats["curves"])
            (line,) = ax.plot(x, stats["median"], marker="o", ms=3, label=arm)
            lo, hi = np.quantile(curves, 0.25, axis=0), np.quantile(curves, 0.75, axis=0)
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.12)
        ax.axhline(land["optimum"], color="k", lw=0.8, ls="--")
        ax.axhline(0.95 * land["optimum"], color="k", lw=0.6, ls=":")
        ax.set_title(land["name"], fontsize=9)
        ax.set_xlabel("fine-tunes")
        ax.set_ylabel("true J of the final selection")
        ax.legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=int, default=16)
    parser.add_argument("--q", type=int, default=4)
    parser.add_argument("--rollouts", type=int, default=4, help="rollouts per objective view per fine-tune")
    parser.add_argument("--landscapes", default="narrow,medium,broad,flat", help="synthetic ones, by name")
    parser.add_argument("--recorded", default="", help="landscape files of format 2 to replay too (comma-separated)")
    parser.add_argument("--arms", default=",".join(ARMS))
    parser.add_argument("--png", default="docs/composite_replay.png")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/benchmarks and results alone")
    parser.add_argument(
        "--only", action="store_true", help="replay and keep these landscapes' results, but write no table"
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    synthetic = synthetic_landscapes(args.rollouts)
    lands = [synthetic[name] for name in args.landscapes.split(",") if name]
    lands += [RecordedPerViewLandscape.load(ROOT / path, args.rollouts) for path in args.recorded.split(",") if path]
    settings = {k: getattr(args, k) for k in ("seeds", "budget", "q", "rollouts", "arms")}
    results = [replay_or_reuse(land, settings, args.no_record) for land in lands]
    text = table(results, args.q, args.budget)
    print(text)
    if args.no_record:
        return 0
    if args.only:
        return 0  # part of a larger table: the run that names every landscape writes it
    write_json(RESULTS / "composite_replay.json", {"results": results, "machine": machine(), "args": vars(args)})
    plot(results, ROOT / args.png, args.q, args.budget)
    verdicts = "\n".join(f"- {r['landscape']['name']}: {verdict(r, args.budget)}" for r in results)
    seconds = {arm: sum(r["arms"][arm]["seconds"] for r in results if arm in r["arms"]) for arm in args.arms.split(",")}
    update_section(
        "composite_replay",
        f"""## Composite against scalar Vantage, random and grid on per-view landscapes

`{reproduce_command("composite_replay.py", parser, args)}`: the synthetic per-view landscapes of
`experiments/_shared/per_view_landscapes.py` at the Lift run's {len(lands[0].objective)} objective views (and any
recorded landscape named: its mounts, each answered by draws at its recorded per-view rates),
{args.rollouts} rollouts per view per fine-tune, q = {args.q}, {args.seeds} seeds. Score: the
*true* J of each strategy's final selection (Vantage arms: highest posterior mean of their own model; random
and grid: best observed), median over seeds; reach: median fine-tunes until that selection is within 95% of
the landscape's best (> {args.budget}: the median seed never got there).

{text}

The same histories scored by the other selection rules (the Vantage arms' headline is `posterior_mean`):

{rules_table(results, args.q, args.budget)}

Composite Vantage against the bar (median after 12 ≥ random's and grid's / reach ≤ half of random's):

{verdicts}

CPU seconds per arm for all replays: {", ".join(f"{a} {s:.0f}" for a, s in seconds.items())}.

![composite replay](docs/{Path(args.png).name})
""",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
