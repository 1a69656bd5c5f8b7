"""Replay the plan search on the synthetic set landscapes: does searching whole plans beat a random plan?

The landscapes, mounts, objective and binomial draws are ``set_replay``'s (a fine-tune on a set S of views
lifts each objective view as a noisy OR of its views' lifts). Arms, at K views per final fine-tune:

* ``plan_search``: ``n_init`` plans of K views along its seeded design, then ``rounds`` rounds of ``q`` by
  the GP over the plans' centroid and spread (``vantage.optim.strategies.plans``), each plan one fine-tune
  answered by Binomial(rollouts, f(S, φ_j)) at every objective view; its choice: the best observed plan;
* ``vr`` (VR-K: K random mounts) and ``grid_set`` (grid-K: K space-filling mounts), one fine-tune each;
* ``cover:max``: ``vantage_cover`` with the same number of single-view search fine-tunes, then its set;
* the greedy oracle on the true J (a reference no strategy can see).

Each is scored by the true J of its final set over ``--seeds`` seeds (the seeds vary the strategies' random
choices and the draws); plan search against each other arm is paired by seed.

    .venv/bin/python experiments/plan_replay/plan_replay.py [--seeds 20] [--sizes 2,4] [--rounds 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "_shared"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "set_replay"))
from per_view_landscapes import MODELS, lift_objective_views

from _report import machine, publish
from set_replay import (
    MOUNTS,
    CoverArm,
    SetLandscape,
    add_replay_arguments,
    greedy_oracle,
    one_fine_tune_arm,
    run_vantage_cover,
)
from vantage.optim.strategies import make_strategy, preset_config
from vantage.viewpoints import Viewpoint

OTHERS = ("vr", "grid_set", "cover:max")


def run_plan_search(land: SetLandscape, size: int, seed: int, n_init: int, rounds: int, q: int) -> list[Viewpoint]:
    """A whole plan_search study; the views of its best observed plan."""
    config = preset_config("vantage", strategy="plan_search", set_size=size, n_init=n_init, q=q, seed=seed,
                           candidates=[m.as_list() for m in MOUNTS])  # fmt: skip
    strategy = make_strategy(config)
    rng = np.random.default_rng([seed, 7])
    for _ in range(1 + rounds):
        views = strategy.ask()
        for view, context in zip(views, strategy.last_contexts, strict=True):
            strategy.tell(view, *land.draw([*context, view], rng))
    best = strategy.best()
    assert best is not None
    return [*best.context, best.view]


def replay(land: SetLandscape, size: int, seeds: int, n_init: int, rounds: int, q: int) -> dict:
    started = time.perf_counter()
    budget = n_init + rounds * q
    scores: dict[str, list[float]] = {"plan_search": [], **{name: [] for name in OTHERS}}
    for seed in range(seeds):
        scores["plan_search"].append(land.true(run_plan_search(land, size, seed, n_init, rounds, q)))
        scores["vr"].append(land.true(one_fine_tune_arm("vr", size, seed)))
        scores["grid_set"].append(land.true(one_fine_tune_arm("grid_set", size, seed)))
        scores["cover:max"].append(land.true(run_vantage_cover(land, size, seed, CoverArm(), budget)))
    searched = np.array(scores["plan_search"])
    paired = {}
    for name in OTHERS:
        diff = searched - np.array(scores[name])
        paired[name] = {"better": int((diff > 0).sum()), "worse": int((diff < 0).sum()),
                        "median_diff": round(float(np.median(diff)), 4)}  # fmt: skip
    return {
        "landscape": land.name,
        "size": size,
        "oracle": round(land.true(greedy_oracle(land, size)), 4),
        "median": {arm: round(float(np.median(v)), 4) for arm, v in scores.items()},
        "plan_search_vs": paired,
        "finetunes": {"plan_search": budget, "vr": 1, "grid_set": 1, "cover:max": budget + (size > 1)},
        "scores": {arm: [round(x, 4) for x in v] for arm, v in scores.items()},
        "seconds": round(time.perf_counter() - started, 1),
    }


def markdown(result: dict, command: str) -> str:
    budget = result["n_init"] + result["rounds"] * result["q"]
    lines = [
        "## Searching whole plans: `plan_search` on synthetic set landscapes",
        "",
        f"`experiments/plan_replay/plan_replay.py`: `set_replay`'s landscapes (a fine-tune on a set of views "
        f"lifts each objective view as a noisy OR of its views' lifts), the Lift run's {result['objective_views']} "
        f"objective views × {result['rollouts']} rollouts and 21 candidate mounts; {result['seeds']} seeds. "
        f"`plan_search` spends {budget} fine-tunes ({result['n_init']} design plans, then {result['rounds']} "
        f"rounds of {result['q']}), each on a whole plan of K views; `vantage_cover` (`max`) as many single-view "
        "search fine-tunes and one on its set; VR-K and grid-K one fine-tune. Score: the true J of each arm's "
        "final K-view fine-tune; plan search against each arm paired by seed (seeds better / worse, median "
        "difference).",
        "",
        "| landscape | K | greedy oracle | plan search | VR-K | grid-K | cover | vs VR-K | vs grid-K | vs cover |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["replays"]:
        m, p = r["median"], r["plan_search_vs"]
        cells = [f"{p[a]['better']} / {p[a]['worse']} ({p[a]['median_diff']:+.3f})" for a in OTHERS]
        lines.append(f"| {r['landscape']} | {r['size']} | {r['oracle']:.3f} | {m['plan_search']:.3f} | {m['vr']:.3f} "
                     f"| {m['grid_set']:.3f} | {m['cover:max']:.3f} | {' | '.join(cells)} |")  # fmt: skip
    lines += ["", f"Reproduce: `{command}` ({result['seconds']:.0f} s in one process, on a shared machine).", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_replay_arguments(parser)
    parser.add_argument("--n-init", type=int, default=4, help="the plan search's design plans")
    parser.add_argument("--rounds", type=int, default=2, help="its rounds after the design")
    parser.add_argument("--q", type=int, default=4, help="plans per round")
    args = parser.parse_args()
    torch.set_num_threads(1)
    objective = lift_objective_views()
    started = time.perf_counter()
    replays = []
    for name in args.landscapes.split(","):
        if name not in MODELS:
            parser.error(f"unknown landscape {name!r}: choose from {', '.join(MODELS)}")
        land = SetLandscape(name, MODELS[name], objective, args.rollouts)
        for size in (int(k) for k in args.sizes.split(",")):
            replays.append(replay(land, size, args.seeds, args.n_init, args.rounds, args.q))
            print(f"{name} K={size}: {replays[-1]['median']} oracle {replays[-1]['oracle']}", flush=True)
    result = {
        "seeds": args.seeds,
        "rollouts": args.rollouts,
        "objective_views": len(objective),
        "n_init": args.n_init,
        "rounds": args.rounds,
        "q": args.q,
        "replays": replays,
        "seconds": round(time.perf_counter() - started, 1),
        "machine": machine(),
    }
    publish("plan_replay", "plan_replay.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
