"""The final choice of a study, best observed against the GP's posterior mean, replayed on a landscape.

Each replayed study (as ``vantage landscape replay``: fresh Binomial(trials, p) draws at the recorded rate of
the view asked for) is scored after k fine-tunes by the *recorded* (true) success of the view each
selection rule would deploy: ``best_observed`` (the paper's) and ``posterior_mean`` (the observed view
whose GP posterior mean is highest, the strategy's own GP settings). Both rules see the same
observations on the same seeds, so their difference is the rule alone.

    .venv/bin/python experiments/selection_rules/selection_rules.py [--landscape landscapes/lift_bc_cpu.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, ROOT, reproduce_command, update_section
from vantage.fileio import write_json
from vantage.landscapes.recorded import RecordedLandscape
from vantage.landscapes.replay import SPACES, arm_config, ask_and_tell, binomial_answer
from vantage.optim.selection import choose
from vantage.optim.strategies import StrategyConfig, make_strategy

RULES = ("best_observed", "posterior_mean")


def replay_rules(
    landscape: RecordedLandscape, config: StrategyConfig, budget: int, seed: int
) -> dict[str, list[float]]:
    """Per rule, the true success of its choice after each of ``budget`` evaluations of one replayed study."""
    strategy = make_strategy(config)
    answer = binomial_answer(landscape, landscape.trials, np.random.default_rng([seed, 7]))
    curves: dict[str, list[float]] = {rule: [] for rule in RULES}
    for _ in ask_and_tell(strategy, answer, budget, config.q):
        for rule in RULES:
            pick = choose(strategy.observations, rule, config.gp, seed=seed)
            chosen = strategy.observations[pick.index].view
            curves[rule].append(landscape(chosen.h, chosen.v))
    return curves


def compare(landscape: RecordedLandscape, arms: list[str], seeds: int, budget: int, q: int, mounts: bool) -> dict:
    """Per arm and rule: the per-seed curves' median, and per checkpoint the seeds where the GP's choice is
    at least as good / strictly better / worse than the best observed."""
    out: dict = {"mounts": mounts, "arms": {}}
    for arm in arms:
        runs = [replay_rules(landscape, arm_config(arm, s, budget, q, landscape.views if mounts else None), budget, s)
                for s in range(seeds)]  # fmt: skip
        curves = {rule: np.array([r[rule] for r in runs]) for rule in RULES}
        diff = curves["posterior_mean"] - curves["best_observed"]
        out["arms"][arm] = {
            **{rule: np.median(c, axis=0).round(4).tolist() for rule, c in curves.items()},
            "better": (diff > 1e-12).sum(axis=0).tolist(),
            "worse": (diff < -1e-12).sum(axis=0).tolist(),
            "mean_gain": diff.mean(axis=0).round(4).tolist(),
        }
    return out


def table(runs: list[dict], checkpoints: list[int], seeds: int) -> str:
    head = " | ".join(f"after {k}: best observed / posterior mean (GP better, worse)" for k in checkpoints)
    lines = [f"| search over | strategy | {head} |", "|---|---|" + "---|" * len(checkpoints)]
    for run in runs:
        for arm, stats in run["arms"].items():
            cells = " | ".join(
                f"{stats['best_observed'][k - 1]:.3f} / {stats['posterior_mean'][k - 1]:.3f} "
                f"({stats['better'][k - 1]}, {stats['worse'][k - 1]} of {seeds})"
                for k in checkpoints
            )
            lines.append(f"| {SPACES[run['mounts']]} | {arm} | {cells} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--landscape", default="landscapes/lift_bc_cpu.json")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=int, default=12)
    parser.add_argument("--q", type=int, default=4)
    parser.add_argument("--arms", default="vantage,random,grid")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/benchmarks and results alone")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    landscape = RecordedLandscape.load(ROOT / args.landscape)
    runs = [compare(landscape, args.arms.split(","), args.seeds, args.budget, args.q, m) for m in (False, True)]
    checkpoints = [k for k in (args.q, 2 * args.q, 3 * args.q) if k <= args.budget]
    text = table(runs, checkpoints, args.seeds)
    print(text)
    if args.no_record:
        return 0
    write_json(RESULTS / "selection_rules.json", {"landscape": args.landscape, "seeds": args.seeds, "runs": runs})
    update_section(
        "selection_rules",
        f"""## Final selection: best observed against the GP's posterior mean

`{reproduce_command("selection_rules.py", parser, args)}`: the replay of `vantage landscape replay`
({len(landscape.views)} recorded views, {landscape.trials} trials each, q = {args.q}, {args.seeds} seeds); after
k fine-tunes each rule picks one observed view and is scored by that view's *recorded* success (median
over seeds). Both rules see the same observations; in brackets, on how many seeds the posterior-mean
choice is better and worse than the best-observed one.

{text}
""",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
