"""Replay the viewpoint-search strategies offline on a recorded (real) success landscape.

A landscape file (``benchmarks/landscapes/*.json``, written by ``lift_landscape.py``) holds, for each
recorded view, the successes out of trials of π0 fine-tuned on it. A replayed study answers each ask
with the nearest recorded view (distance in normalized ν, where one unit spans all of h or all of v)
and a fresh Binomial(trials, p) draw with p that view's recorded rate, so seeds differ only by the
strategies' own choices and the resampling. The score after k evaluations is the recorded rate of the
view with the highest *observed* success so far (the paper's final selection); the summary is the
median over seeds and the evaluations each strategy needs to reach 95% of the landscape's best.

    .venv/bin/python benchmarks/landscape_replay.py [--landscape benchmarks/landscapes/lift_bc_cpu.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import RESULTS, ROOT, reproduce_command, update_section
from sample_efficiency import ARMS, summarize
from vantage.errors import VantageError
from vantage.fileio import atomic_path, write_json
from vantage.optim.landscapes import best_so_far
from vantage.optim.strategies import StrategyConfig
from vantage.viewpoints import Viewpoint


class RecordedLandscape:
    """f(h, v) = the recorded success rate of the nearest recorded view."""

    def __init__(self, records: list[dict]) -> None:
        if not records:
            raise VantageError("the landscape has no views: record it with benchmarks/lift_landscape.py")
        self.views = [Viewpoint(*r["view"]) for r in records]
        self.rates = np.array([r["successes"] / r["trials"] for r in records])
        self.trials = int(min(r["trials"] for r in records))
        self._nu = np.array([v.to_unit() for v in self.views])
        self.optimum = float(self.rates.max())

    @classmethod
    def load(cls, path: str | Path) -> RecordedLandscape:
        data = json.loads(Path(path).read_text())
        if data.get("format") != "vantage-landscape":
            raise VantageError(f"{path}: not a landscape file (format {data.get('format')!r})")
        return cls(data["views"])

    def nearest(self, h: float, v: float) -> int:
        nu = np.array(Viewpoint(h, v).to_unit())
        return int(np.argmin(np.linalg.norm(self._nu - nu, axis=1)))

    def __call__(self, h: float, v: float) -> float:
        return float(self.rates[self.nearest(h, v)])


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


def arm_config(arm: str, seed: int, budget: int, q: int, mounts: list[Viewpoint] | None) -> StrategyConfig:
    """The strategy config of ``arm``; with ``mounts`` it searches only those views (a finite candidate set)."""
    config = ARMS[arm](seed, budget, q)
    if mounts is None:
        return config
    return StrategyConfig.model_validate({**config.model_dump(), "candidates": [v.as_list() for v in mounts]})


def replay(
    landscape: RecordedLandscape, arms: list[str], seeds: int, budget: int, q: int, mounts: bool = False
) -> dict:
    """Best-so-far curves of each arm over ``seeds`` replays; ``mounts``: search only the recorded views.

    Over all of Θ (the default) every ask is answered by its nearest recorded view; with ``mounts``
    the strategies choose among the recorded views themselves, as ``vantage run`` does with
    ``study.optimizer.candidates``.
    """
    results: dict = {"optimum": landscape.optimum, "trials": landscape.trials, "mounts": mounts, "arms": {}}
    target = 0.95 * landscape.optimum
    views = landscape.views if mounts else None
    for arm in arms:
        curves = np.array(
            [
                best_so_far(landscape, arm_config(arm, s, budget, q, views), budget, landscape.trials, s)
                for s in range(seeds)
            ]
        )
        reach = evaluations_to_reach(curves, target)
        results["arms"][arm] = {
            **summarize(curves),
            "reach_95": reach,
            "median_reach_95": median_reach(reach, budget),
            "reached": sum(r is not None for r in reach),
        }
    return results


SPACES = {False: "all of Θ, nearest recorded view", True: "the recorded views as candidate mounts"}


def plot(runs: list[dict], path: Path, title: str) -> None:
    """One panel per search space: median best-so-far (interquartile band) against fine-tunes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * len(runs), 3.8))
    axes = fig.subplots(1, len(runs), squeeze=False)[0]
    for ax, results in zip(axes, runs, strict=True):
        x = np.arange(1, results["budget"] + 1)
        for arm, stats in results["arms"].items():
            label = f"{arm} (95% at {stats['median_reach_95']})"
            (line,) = ax.step(x, stats["median"], where="post", label=label)
            ax.fill_between(x, stats["q25"], stats["q75"], step="post", color=line.get_color(), alpha=0.15)
        ax.axhline(results["optimum"], color="k", lw=0.8, ls="--", label="landscape best")
        ax.axhline(0.95 * results["optimum"], color="k", lw=0.6, ls=":")
        ax.set_xlabel("fine-tunes (evaluations)")
        ax.set_ylabel("recorded success of best-observed view")
        ax.set_title(f"search over {SPACES[results['mounts']]}", fontsize=9)
        ax.set_ylim(0, min(1.0, results["optimum"] * 1.25 + 0.05))
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")


def summary_table(runs: list[dict], checkpoints: list[int]) -> str:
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--landscape", default="benchmarks/landscapes/lift_bc_cpu.json")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=int, default=16)
    parser.add_argument("--q", type=int, default=4)
    parser.add_argument("--arms", default="vantage,random,grid")
    parser.add_argument("--png", default="docs/lift_landscape_replay.png")
    parser.add_argument("--no-record", action="store_true", help="print only; leave BENCHMARKS.md and results alone")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    landscape = RecordedLandscape.load(ROOT / args.landscape)
    runs = []
    for mounts in (False, True):
        results = replay(landscape, args.arms.split(","), args.seeds, args.budget, args.q, mounts=mounts)
        results.update(seeds=args.seeds, budget=args.budget, q=args.q, landscape=args.landscape)
        runs.append(results)
    checkpoints = sorted({k for k in (args.q, 2 * args.q, 3 * args.q, args.budget) if k <= args.budget})
    table = summary_table(runs, checkpoints)
    print(table)
    if args.no_record:
        return 0
    write_json(RESULTS / "landscape_replay.json", {"runs": runs})
    plot(runs, ROOT / args.png, f"replay on {Path(args.landscape).name}, median of {args.seeds} seeds")
    best = landscape.views[int(np.argmax(landscape.rates))]
    update_section(
        "landscape_replay",
        f"""## Replay on the recorded Lift landscape

`{reproduce_command("landscape_replay.py", parser, args)}`: {len(landscape.views)} recorded views (best
{best} at {landscape.optimum:.3f}, {landscape.trials} trials each); every evaluation is a fresh
Binomial({landscape.trials}, p) draw with p the recorded rate of the view asked for (over all of Θ: of
its nearest recorded view); q = {args.q}; {args.seeds} seeds. Score after k fine-tunes: the recorded
success of the best-*observed* view (median over seeds); target: 95% of the landscape's best. Grid asks
the same views on every seed (a fixed design), so its seeds differ only in the binomial draws.

{table}

![replay](docs/{Path(args.png).name})
""",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
