"""Sample efficiency of the viewpoint-search strategies on synthetic success landscapes.

For each landscape, strategy and seed, run a study of ``budget`` evaluations (batches of q, each
evaluation draws Binomial(trials, f(view)) successes) and record, after every evaluation, the true
success f of the view with the highest *observed* success so far (the paper's final selection).
Reports the median (and quartiles) over seeds into ``benchmarks/results/sample_efficiency.json``
and plots the curves into ``docs/sample_efficiency.png``.

    .venv/bin/python experiments/sample_efficiency/sample_efficiency.py            # full run: 20 seeds, 24 evaluations
    .venv/bin/python experiments/sample_efficiency/sample_efficiency.py --seeds 4  # quick look
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from vantage.landscapes.replay import ARMS, best_so_far, summarize
from vantage.landscapes.synthetic import LANDSCAPES

ROOT = Path(__file__).resolve().parents[2]


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results["landscapes"])
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        entry = results["landscapes"][name]
        x = np.arange(1, results["budget"] + 1)
        for arm, stats in entry["arms"].items():
            (line,) = ax.plot(x, stats["median"], label=arm)
            ax.fill_between(x, stats["q25"], stats["q75"], color=line.get_color(), alpha=0.15)
        ax.axhline(entry["optimum"], color="k", lw=0.8, ls="--")
        ax.set_title(name)
        ax.set_xlabel("evaluations")
        ax.set_ylim(0, 1)
    axes[0][0].set_ylabel("true success of best-observed view")
    axes[0][-1].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"median over {results['seeds']} seeds (IQR shaded), {results['trials']} trials per evaluation")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=int, default=24)
    parser.add_argument("--q", type=int, default=4)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--landscapes", default="narrow_peak,broad_regions,ridge,smooth")
    parser.add_argument("--arms", default="vantage,vantage-paper,random,grid")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sample_efficiency.json"))
    parser.add_argument("--png", default=str(ROOT / "docs" / "sample_efficiency.png"))
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    results: dict = {
        "seeds": args.seeds,
        "budget": args.budget,
        "q": args.q,
        "trials": args.trials,
        "configs": {},
        "landscapes": {},
    }
    arms = args.arms.split(",")
    for arm in arms:
        results["configs"][arm] = ARMS[arm](0, args.budget, args.q).model_dump(mode="json")
    for name in args.landscapes.split(","):
        land = LANDSCAPES[name]
        entry: dict = {"optimum": round(land.optimum, 4), "arms": {}}
        for arm in arms:
            t0 = time.perf_counter()
            curves = np.array(
                [
                    best_so_far(land, ARMS[arm](s, args.budget, args.q), args.budget, args.trials, s)
                    for s in range(args.seeds)
                ]
            )
            stats = summarize(curves)
            stats["within_0.05_at_end"] = int((curves[:, -1] >= land.optimum - 0.05).sum())
            stats["seconds"] = round(time.perf_counter() - t0, 1)
            entry["arms"][arm] = stats
            med = stats["median"]
            print(
                f"{name:14s} {arm:14s} median best@8 {med[7]:.3f} @16 {med[15]:.3f} @{args.budget} {med[-1]:.3f}"
                f"  within .05: {stats['within_0.05_at_end']}/{args.seeds}  ({stats['seconds']} s)",
                flush=True,
            )
        results["landscapes"][name] = entry
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n")
    if args.png:
        plot(results, Path(args.png))
    print(f"wrote {out}" + (f" and {args.png}" if args.png else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
