"""Replay set strategies on synthetic set landscapes: which K views should one fine-tune train on?

The generative model of ``per_view_landscapes.py`` extended to a fine-tune on a set S of views: each
view's data lifts the views near it independently, so (a noisy OR)

    f(S, φ) = b(φ) + (1 − b(φ)) · (1 − Π_{θ ∈ S} (1 − g · q(θ) · exp(−½ d(θ, φ)² / r²)))

and J(S) = mean_j f(S, φ_j) over the Lift run's 26 objective views. Arms, all over the Lift run's 21
candidate mounts and at equal views (K) per final fine-tune:

* ``vantage_set``: K stages of ``stage_budget`` fine-tunes (4 initial + 2 rounds of 4, the Lift run's
  budget), each fine-tune answered by Binomial(rollouts, f(S ∪ {θ}, φ_j)) at every objective view;
* ``vr``: K random mounts (VR-K), one fine-tune;
* ``grid_set``: K space-filling mounts (grid-K), one fine-tune;
* ``vantage_cover``: one search of ``stage_budget`` single-view fine-tunes, told per view, then the
  K of them predicted to cover the objective's views best together (rule ``max`` or ``noisy_or``,
  from the observed rates or, with the composite model, its posterior), and one fine-tune on the set;
* ``greedy-oracle``: the greedy set built on the *true* J (a reference no strategy can see).

Each is scored by the true J of its final set, over 20 seeds (the landscapes are fixed; the seeds
vary the strategies' random choices and the binomial draws).

    .venv/bin/python experiments/set_replay/set_replay.py [--seeds 20] [--sizes 2,4] \\
        [--landscapes narrow,medium,broad,flat]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "_shared"))
from per_view_landscapes import MODELS, FineTuneModel, lift_objective_views

from _report import machine, publish
from vantage.optim.observations import ViewResult
from vantage.optim.selection import best_observed
from vantage.optim.strategies import StrategyConfig, make_strategy, preset_config
from vantage.viewpoints import Viewpoint

#: the Lift CPU run's 21 candidate mounts (configs/lift_cpu_table1.yaml)
MOUNTS = [Viewpoint(h, v) for v in (-30.0, 0.0, 30.0) for h in (-77.14, -51.43, -25.71, 0.0, 25.71, 51.43, 77.14)]


class SetLandscape:
    """True per-view success of a fine-tune on a set of views (module docstring)."""

    def __init__(self, name: str, model: FineTuneModel, objective: list[Viewpoint], rollouts: int) -> None:
        self.name, self.model, self.rollouts, self.objective = name, model, rollouts, objective
        self._phi = np.array([[v.h, v.v] for v in objective])
        m = model
        self._base = m.base_min + (m.base_max - m.base_min) * np.exp(-0.5 * (self._phi**2).sum(-1) / m.base_width**2)

    def _lift(self, view: Viewpoint) -> np.ndarray:
        m = self.model
        theta = np.array([view.h, view.v])
        teach = 1.0 - m.depth * (1.0 - np.exp(-0.5 * ((theta - np.array(m.best_at)) ** 2).sum() / m.spread**2))
        return m.gain * teach * np.exp(-0.5 * ((self._phi - theta) ** 2).sum(-1) / m.reach**2)

    def rates(self, views: list[Viewpoint]) -> np.ndarray:
        """f(S, φ_j) at every objective view."""
        miss = np.prod([1.0 - self._lift(v) for v in views], axis=0) if views else np.ones(len(self._phi))
        return self._base + (1.0 - self._base) * (1.0 - miss)

    def true(self, views: list[Viewpoint]) -> float:
        return float(self.rates(views).mean())

    def draw_per_view(self, views: list[Viewpoint], rng: np.random.Generator) -> tuple[ViewResult, ...]:
        """One evaluation of the fine-tune on ``views``, split by objective view."""
        counts = rng.binomial(self.rollouts, self.rates(views))
        return tuple(ViewResult(phi, int(c), self.rollouts) for phi, c in zip(self.objective, counts, strict=True))

    def draw(self, views: list[Viewpoint], rng: np.random.Generator) -> tuple[int, int]:
        """One evaluation of the fine-tune on ``views``: successes and trials over the objective views."""
        per_view = self.draw_per_view(views, rng)
        return sum(r.successes for r in per_view), sum(r.trials for r in per_view)


def greedy_oracle(land: SetLandscape, size: int) -> list[Viewpoint]:
    chosen: list[Viewpoint] = []
    for _ in range(size):
        rest = [m for m in MOUNTS if m not in chosen]
        chosen.append(max(rest, key=lambda m: land.true([*chosen, m])))
    return chosen


@dataclass(frozen=True)
class SetArm:
    """A vantage_set variant: each stage's fine-tunes (``n_init`` + ``rounds`` × ``q``) and how it begins."""

    rounds: int
    stage_start: str = "design"
    n_init: int = 4
    q: int = 4

    @property
    def stage_budget(self) -> int:
        return self.n_init + self.rounds * self.q


#: the headline arm (the Lift run's per-stage budget) and the cheaper variants measured beside it
SET_ARMS = {
    "vantage_set": SetArm(rounds=2),
    "vantage_set, previous": SetArm(rounds=2, stage_start="previous"),
    "vantage_set, 8 a stage": SetArm(rounds=1),
    "vantage_set, 8 a stage, previous": SetArm(rounds=1, stage_start="previous"),
}


def run_vantage_set(land: SetLandscape, size: int, seed: int, arm: SetArm) -> list[Viewpoint]:
    """A whole vantage_set study; the final fine-tune's views (S of the last stage plus its choice)."""
    config = preset_config("vantage", strategy="vantage_set", set_size=size, stage_budget=arm.stage_budget,
                           n_init=arm.n_init, q=arm.q, stage_start=arm.stage_start, seed=seed,
                           candidates=[m.as_list() for m in MOUNTS])  # fmt: skip
    strategy = make_strategy(config)
    rng = np.random.default_rng([seed, 7])
    while views := strategy.ask():
        context = list(strategy.last_context)
        for view in views:
            strategy.tell(view, *land.draw([*context, view], rng))
    last = [strategy.observations[i] for i in strategy.final_pool(strategy.observations)]
    best = last[best_observed([o.rate for o in last], [o.trials for o in last])]
    return [*best.context, best.view]


@dataclass(frozen=True)
class CoverArm:
    """A vantage_cover variant: the surrogate of its search and how it predicts a set from its members."""

    model: str = "scalar"
    coverage: str = "max"


#: vantage_cover's variants: the coverage rule, and raw per-view rates against the composite posterior
COVER_ARMS = {
    "cover:max": CoverArm(),
    "cover:noisy_or": CoverArm(coverage="noisy_or"),
    "cover:composite": CoverArm(model="composite"),
}


def run_vantage_cover(land: SetLandscape, size: int, seed: int, arm: CoverArm, budget: int) -> list[Viewpoint]:
    """A whole vantage_cover study (every fine-tune told per objective view); its final fine-tune's views."""
    mounts = [m.as_list() for m in MOUNTS]
    config = preset_config("vantage", strategy="vantage_cover", set_size=size, stage_budget=budget, seed=seed,
                           model=arm.model, coverage=arm.coverage, candidates=mounts)  # fmt: skip
    strategy = make_strategy(config)
    rng = np.random.default_rng([seed, 7])
    while views := strategy.ask():
        context = list(strategy.last_context)
        for view in views:
            per_view = land.draw_per_view([*context, view], rng)
            strategy.tell(view, sum(r.successes for r in per_view), sum(r.trials for r in per_view), per_view)
    (final,) = [strategy.observations[i] for i in strategy.final_pool(strategy.observations)]
    return [*final.context, final.view]


def one_fine_tune_arm(strategy: str, size: int, seed: int) -> list[Viewpoint]:
    config = StrategyConfig(strategy=strategy, vr_views=size, seed=seed, candidates=[m.as_list() for m in MOUNTS])
    return make_strategy(config).ask()


def replay(
    land: SetLandscape, size: int, seeds: int, arms: dict[str, SetArm], covers: dict[str, CoverArm] | None = None
) -> dict:
    started = time.perf_counter()
    covers = covers or {}
    budget = arms["vantage_set"].stage_budget
    scores: dict[str, list[float]] = {name: [] for name in [*arms, *covers]} | {"vr": [], "grid_set": []}
    for seed in range(seeds):
        for name, arm in arms.items():
            scores[name].append(land.true(run_vantage_set(land, size, seed, arm)))
        for name, cover in covers.items():
            scores[name].append(land.true(run_vantage_cover(land, size, seed, cover, budget)))
        scores["vr"].append(land.true(one_fine_tune_arm("vr", size, seed)))
        scores["grid_set"].append(land.true(one_fine_tune_arm("grid_set", size, seed)))
    oracle = land.true(greedy_oracle(land, size))
    vs = np.array(scores["vantage_set"])
    return {
        "landscape": land.name,
        "size": size,
        "oracle": round(oracle, 4),
        "median": {arm: round(float(np.median(v)), 4) for arm, v in scores.items()},
        "wins_over": {arm: int(np.sum(vs > np.array(v))) for arm, v in scores.items() if arm != "vantage_set"},
        "ties_with": {arm: int(np.sum(vs == np.array(v))) for arm, v in scores.items() if arm != "vantage_set"},
        "finetunes": {
            **{name: size * arm.stage_budget for name, arm in arms.items()},
            **{name: budget + (size > 1) for name in covers},
            "vr": 1,
            "grid_set": 1,
        },
        "vs_headline": {
            name: _paired(scores[name], scores["vantage_set"]) for name in [*arms, *covers] if name != "vantage_set"
        },
        "cover_vs": {
            name: {other: _paired(scores[name], scores[other]) for other in ("vr", "grid_set")} for name in covers
        },
        "scores": {arm: [round(x, 4) for x in v] for arm, v in scores.items()},
        "seconds": round(time.perf_counter() - started, 1),
    }


def _paired(variant: list[float], headline: list[float]) -> dict[str, float | int]:
    """Seeds where a variant's final set is better / worse than the headline arm's, and the median difference."""
    diff = np.array(variant) - np.array(headline)
    return {
        "better": int((diff > 0).sum()),
        "worse": int((diff < 0).sum()),
        "median_diff": round(float(np.median(diff)), 4),
    }


def markdown(result: dict, command: str) -> str:
    lines = [
        "## Choosing K views: set strategies on synthetic set landscapes",
        "",
        f"`experiments/set_replay/set_replay.py`: the per-view fine-tuning model extended to a fine-tune on a set of "
        f"views (a noisy OR of each view's lift), the Lift run's {result['objective_views']} objective "
        f"views × {result['rollouts']} rollouts and 21 candidate mounts; {result['seeds']} seeds. Score: the "
        "true J (mean success over the objective views) of each arm's final K-view fine-tune; "
        f"`vantage_set` spends {result['stage_budget']} fine-tunes per stage (K stages), VR-K and grid-K one.",
        "",
        "| landscape | K | greedy oracle | vantage_set (median) | VR-K (median) | grid-K (median) "
        "| vantage_set above VR-K (seeds) | above grid-K (seeds) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["replays"]:
        m, w, t = r["median"], r["wins_over"], r["ties_with"]
        lines.append(
            f"| {r['landscape']} | {r['size']} | {r['oracle']:.3f} | {m['vantage_set']:.3f} | {m['vr']:.3f} | "
            f"{m['grid_set']:.3f} | {w['vr']}/{result['seeds']} (ties {t['vr']}) | "
            f"{w['grid_set']}/{result['seeds']} (ties {t['grid_set']}) |"
        )
    covers = list(result.get("covers", {}))
    if covers:
        lines += [
            "",
            "One search instead of K (`vantage_cover`): the stage-1 search of single-view fine-tunes, told per "
            "objective view, then the K views predicted to cover the objective's views best together (`max`: each "
            "view as its best member; `noisy_or`: members lift a view independently; `composite`: `max` on the "
            "composite GP's posterior, whose search is also composite, instead of the observed rates), and one "
            "fine-tune on them. Same seeds; paired counts of "
            "seeds better / worse:",
            "",
            "| landscape | K | arm | fine-tunes | median J | vs `vantage_set` | vs VR-K | vs grid-K |",
            "|---|---:|---|---:|---:|---:|---:|---:|",
        ]
        for r in result["replays"]:
            for name in covers:
                h, v, g = r["vs_headline"][name], r["cover_vs"][name]["vr"], r["cover_vs"][name]["grid_set"]
                lines.append(f"| {r['landscape']} | {r['size']} | {name.removeprefix('cover:')} | "
                             f"{r['finetunes'][name]} | {r['median'][name]:.3f} | {h['better']} / {h['worse']} | "
                             f"{v['better']} / {v['worse']} | {g['better']} / {g['worse']} |")  # fmt: skip
    variants = [name for name in result.get("arms", {}) if name != "vantage_set"]
    if variants:
        lines += [
            "",
            "Cheaper variants beside it, on the same seeds (`previous`: a stage after the first begins with the "
            "4 best views of the stage before instead of its own design; `8 a stage`: 4 initial views and one round "
            "of 4). Median true J, fine-tunes spent, and the seeds where the variant's set is better / worse than "
            "`vantage_set`'s:",
            "",
            "| landscape | K | arm | fine-tunes | median J | vs `vantage_set`: better / worse | median difference |",
            "|---|---:|---|---:|---:|---:|---:|",
        ]
        for r in result["replays"]:
            lines.append(f"| {r['landscape']} | {r['size']} | `vantage_set` | {r['finetunes']['vantage_set']} | "
                         f"{r['median']['vantage_set']:.3f} | | |")  # fmt: skip
            for name in variants:
                p = r["vs_headline"][name]
                lines.append(f"| {r['landscape']} | {r['size']} | {name.removeprefix('vantage_set, ')} | "
                             f"{r['finetunes'][name]} | {r['median'][name]:.3f} | {p['better']} / {p['worse']} | "
                             f"{p['median_diff']:+.3f} |")  # fmt: skip
    lines += ["", f"Reproduce: `{command}` ({result['seconds']:.0f} s in one process, on a shared machine).", ""]
    return "\n".join(lines)


def add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    """The options every replay on these landscapes takes: seeds, set sizes, landscapes, rollouts per view."""
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--sizes", default="2,4")
    parser.add_argument("--landscapes", default=",".join(MODELS))
    parser.add_argument("--rollouts", type=int, default=4)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_replay_arguments(parser)
    parser.add_argument("--covers", default=",".join(COVER_ARMS),
                        help="vantage_cover arms to run beside it (comma-separated names; empty: none)")  # fmt: skip
    parser.add_argument("--variants", action=argparse.BooleanOptionalAction, default=True,
                        help="also the cheaper vantage_set variants (8 fine-tunes a stage, stages begun where the "
                        "last found value)")  # fmt: skip
    args = parser.parse_args()
    torch.set_num_threads(1)
    objective = lift_objective_views()
    arms = {
        name: SET_ARMS[name] for name in ["vantage_set", *(n for n in SET_ARMS if n != "vantage_set" and args.variants)]
    }
    names = [name.strip() for name in args.covers.split(",") if name.strip()]
    if unknown := [name for name in names if name not in COVER_ARMS]:
        parser.error(f"unknown --covers arm {unknown[0]!r}: choose from {', '.join(COVER_ARMS)}")
    covers = {name: COVER_ARMS[name] for name in names}
    started = time.perf_counter()
    replays = []
    for name in args.landscapes.split(","):
        land = SetLandscape(name, MODELS[name], objective, args.rollouts)
        for size in (int(k) for k in args.sizes.split(",")):
            replays.append(replay(land, size, args.seeds, arms, covers))
            print(f"{name} K={size}: {replays[-1]['median']} oracle {replays[-1]['oracle']}", flush=True)
    result = {
        "seeds": args.seeds,
        "rollouts": args.rollouts,
        "objective_views": len(objective),
        "stage_budget": SET_ARMS["vantage_set"].stage_budget,
        "arms": {name: asdict(arm) | {"stage_budget": arm.stage_budget} for name, arm in arms.items()},
        "covers": {name: asdict(arm) for name, arm in covers.items()},
        "replays": replays,
        "seconds": round(time.perf_counter() - started, 1),
        "machine": machine(),
    }
    publish("set_replay", "set_replay.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
