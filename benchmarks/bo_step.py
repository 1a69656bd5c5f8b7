"""One BO step (GP fit + q-UCB batch) for q = 8, n = 100: fast defaults vs the reference settings.

Both optimize the same acquisition function of the same fitted model; their batches are then
scored by one common, finer q-UCB estimate (4096 quasi-MC samples) so that the values compare.
Writes ``benchmarks/results/bo_step.json``.

    nohup .venv/bin/python benchmarks/bo_step.py > bo_step.log 2>&1 &   # a few minutes (reference: 20-50 s/step)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from vantage.landscapes.synthetic import LANDSCAPES
from vantage.optim.acquisition import REFERENCE_SETTINGS, AcquisitionConfig, make_qucb, optimize_qucb
from vantage.optim.models import GPConfig, fit_gp
from vantage.optim.strategies import StrategyConfig

ROOT = Path(__file__).resolve().parent.parent


def data(n: int, trials: int, seed: int, landscape: str) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    rng = np.random.default_rng(seed)
    X = rng.random((n, 2))
    f = LANDSCAPES[landscape]
    p = np.array([f((x[0] - 0.5) * 180, (x[1] - 0.5) * 90) for x in X])
    s = rng.binomial(trials, p)
    return torch.tensor(X), torch.tensor(s, dtype=torch.double), torch.full((n,), float(trials), dtype=torch.double)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--q", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats of the fast step")
    parser.add_argument("--ref-repeats", type=int, default=3, help="timed repeats of the reference step")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--landscape", default="broad_regions")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bo_step.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    X, s, n = data(args.n, 50, 0, args.landscape)
    gp_cfg = GPConfig()
    fast_cfg = StrategyConfig().acquisition
    ref_cfg = AcquisitionConfig(**{**REFERENCE_SETTINGS.model_dump(), "beta": fast_cfg.beta})

    fit_gp(X, s, n, gp_cfg)  # warm-up (imports, first-call overheads)
    step_times, fit_times, fast_acq_times, fast_batches = [], [], [], []
    for r in range(args.repeats):
        t0 = time.perf_counter()
        model = fit_gp(X, s, n, gp_cfg, seed=r)
        t1 = time.perf_counter()
        Xb, _ = optimize_qucb(model, args.q, fast_cfg, seed=r)
        t2 = time.perf_counter()
        step_times.append(t2 - t0)
        fit_times.append(t1 - t0)
        fast_acq_times.append(t2 - t1)
        fast_batches.append(Xb)
        print(f"fast step {r}: fit {t1 - t0:.2f} s + acquisition {t2 - t1:.2f} s", flush=True)

    model = fit_gp(X, s, n, gp_cfg, seed=0)  # the same fitted model for both settings
    ref_times, ref_batches = [], []
    for r in range(args.ref_repeats):
        t0 = time.perf_counter()
        Xr, _ = optimize_qucb(model, args.q, ref_cfg, seed=r)
        ref_times.append(time.perf_counter() - t0)
        ref_batches.append(Xr)
        print(f"reference acquisition {r}: {ref_times[-1]:.1f} s", flush=True)
    fast_same = [optimize_qucb(model, args.q, fast_cfg, seed=r)[0] for r in range(args.ref_repeats)]

    judge = make_qucb(model, fast_cfg.beta, None, mc_samples=4096, seed=12345)
    with torch.no_grad():
        fast_vals = [float(judge(x.unsqueeze(0))) for x in fast_same]
        ref_vals = [float(judge(x.unsqueeze(0))) for x in ref_batches]
    gaps = [(r - f) / abs(r) for f, r in zip(fast_vals, ref_vals, strict=True)]
    med_step, med_ref = statistics.median(step_times), statistics.median(ref_times)
    med_fast_acq = statistics.median(fast_acq_times)
    result = {
        "q": args.q,
        "n": args.n,
        "threads": args.threads,
        "landscape": args.landscape,
        "fast_settings": fast_cfg.model_dump(),
        "reference_settings": ref_cfg.model_dump(),
        "fast_step_median_s": round(med_step, 3),
        "fast_fit_median_s": round(statistics.median(fit_times), 3),
        "fast_acquisition_median_s": round(med_fast_acq, 3),
        "reference_acquisition_median_s": round(med_ref, 3),
        "acquisition_speedup": round(med_ref / med_fast_acq, 1),
        "reference_step_over_fast_step": round((med_ref + statistics.median(fit_times)) / med_step, 1),
        "fast_values": [round(v, 6) for v in fast_vals],
        "reference_values": [round(v, 6) for v in ref_vals],
        "relative_gap": [round(g, 6) for g in gaps],
        "max_relative_gap": round(max(gaps), 6),
        "raw": {"fast_step_s": step_times, "reference_acquisition_s": ref_times},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(
        f"fast step median {med_step:.2f} s (fit {result['fast_fit_median_s']} s), reference acquisition median "
        f"{med_ref:.1f} s, speedup {result['acquisition_speedup']}x; q-UCB fast {fast_vals} vs reference {ref_vals}, "
        f"max relative gap {result['max_relative_gap']:.4%}"
    )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
