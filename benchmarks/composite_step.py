"""One composite BO step (fit + q-UCB batch) for q = 4 on 40 fine-tunes × 67 objective views, on one core.

The target: the composite model's fit and acquisition for q = 4 with 40 trials × 67 views in
at most 5 s on one core. The per-view counts come from the ``medium`` synthetic landscape of
``experiments/_shared/per_view_landscapes.py`` at the paper's 67 objective views (``grid67``), 4 rollouts per view. The
scalar model's step on the same 40 fine-tunes (their summed counts) runs side by side as the baseline.

    .venv/bin/python benchmarks/composite_step.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "_shared"))  # per_view_landscapes.py
from per_view_landscapes import MODELS, PerViewLandscape

from _report import RESULTS, machine, reproduce_command, update_section
from vantage.fileio import write_json
from vantage.optim.acquisition import optimize_qucb
from vantage.optim.composite import composite_domain
from vantage.optim.observations import Observation, ViewResult
from vantage.optim.space import views_to_unit
from vantage.optim.strategies import StrategyConfig
from vantage.optim.surrogate import fit_surrogate
from vantage.viewpoints import Viewpoint, resolve_view_set


def observations(n: int, views: list[Viewpoint], seed: int) -> list[Observation]:
    """``n`` fine-tunes at seeded random views, told per view from the medium landscape (4 rollouts each)."""
    land = PerViewLandscape("medium", MODELS["medium"], views, rollouts=4)
    rng = np.random.default_rng(seed)
    out = []
    for h, v in zip(rng.uniform(-90, 90, n), rng.uniform(-45, 45, n), strict=True):
        theta = Viewpoint(round(h, 2), round(v, 2))
        per_view = tuple(ViewResult(phi, s, k) for phi, s, k in land.draw(theta, rng))
        out.append(Observation(theta, sum(r.successes for r in per_view), sum(r.trials for r in per_view), per_view))
    return out


def composite_step(obs: list[Observation], config: StrategyConfig, q: int, seed: int) -> tuple[float, float, float]:
    """Seconds of (fit, caching the posterior on the search grid, q-UCB) for one composite step."""
    t0 = time.perf_counter()
    model = fit_surrogate(obs, "composite", config.gp, seed=seed)
    t1 = time.perf_counter()
    domain = composite_domain()
    model.cache(domain)
    t2 = time.perf_counter()
    optimize_qucb(model, q, config.acquisition, seed, candidates=domain)
    return t1 - t0, t2 - t1, time.perf_counter() - t2


def scalar_step(obs: list[Observation], config: StrategyConfig, q: int, seed: int) -> float:
    """Seconds of the scalar model's fit + continuous q-UCB on the same fine-tunes."""
    t0 = time.perf_counter()
    model = fit_surrogate(obs, "scalar", config.gp, seed=seed)
    optimize_qucb(model, q, config.acquisition, seed, X_pending=views_to_unit([obs[0].view]))
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--views", default="grid67")
    parser.add_argument("--q", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    views = resolve_view_set(args.views, seed=0)
    obs = observations(args.trials, views, seed=0)
    config = StrategyConfig(model="composite")
    composite_step(obs[:8], config, args.q, 0)  # warm-up: imports and first-call overheads
    rows, scalar = [], []
    for r in range(args.repeats):
        rows.append(composite_step(obs, config, args.q, r))
        scalar.append(scalar_step(obs, config, args.q, r))
        print(f"repeat {r}: composite fit {rows[-1][0]:.2f} s, cache {rows[-1][1]:.2f} s, acquisition "
              f"{rows[-1][2]:.2f} s; scalar step {scalar[-1]:.2f} s", flush=True)  # fmt: skip
    fit, cache, acq = (statistics.median(c) for c in zip(*rows, strict=True))
    total = statistics.median(sum(r) for r in rows)
    result = {
        "trials": args.trials, "views": len(views), "q": args.q, "repeats": args.repeats,
        "fit_cells": config.gp.fit_cells, "composite_step_median_s": round(total, 2),
        "fit_median_s": round(fit, 2), "cache_median_s": round(cache, 2), "acquisition_median_s": round(acq, 2),
        "scalar_step_median_s": round(statistics.median(scalar), 2), "machine": machine(),
    }  # fmt: skip
    write_json(RESULTS / "composite_step.json", result)
    update_section(
        "composite_step",
        f"""## One composite BO step (40 fine-tunes × 67 views, q = 4, one core)

`{reproduce_command("composite_step.py", parser, args)}`: median of {args.repeats} repeats. Composite step
{total:.2f} s (fit on {config.gp.fit_cells} of the {args.trials * len(views)} cells {fit:.2f} s, the joint
posterior on the 37 × 19 search grid {cache:.2f} s, q-UCB over it {acq:.2f} s); the scalar model's step on the
same fine-tunes, side by side: {result["scalar_step_median_s"]:.2f} s. Target: ≤ 5 s.
""",
    )
    print(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
