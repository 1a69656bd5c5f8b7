"""Does the search's score predict the held-out score? Shared against per-view scenes, mount by mount.

For 8 of the 21 mounts of the recorded Lift landscape (`landscapes/lift_bc_cpu_v2.json`, the
ranks 0, 3, 6, 9, 11, 14, 17 and 20 of its recorded counts, so the mounts span its range), π0 is
fine-tuned on D0 ∪ Dθ with `configs/lift_cpu_table1.yaml`'s settings (the job a search runs) and
evaluated over the objective's 26 views × 4 rollouts on the search's scenes (seed 0) and on held-out
ones (seed 1), under each scene design; the shared-scene score on seed 0 is also the landscape's recorded
count (the same fine-tune and scenes), which each mount's record compares. Per design, the Spearman
rank correlation of search and held-out scores over the mounts says how well a search that ranks
mounts by its own score ranks them for new scenes. Each mount's record is merged into the results
file as it ends, so a later sitting (or a fresh clone with the committed file) measures only the rest.

    for i in 1 2 3 4; do MUJOCO_GL=egl OMP_NUM_THREADS=1 \\
        .venv/bin/python experiments/search_prediction/search_prediction.py --shard 0/2 --mounts 1; done &
    for i in 1 2 3 4; do MUJOCO_GL=egl OMP_NUM_THREADS=1 \\
        .venv/bin/python experiments/search_prediction/search_prediction.py --shard 1/2 --mounts 1; done &
    .venv/bin/python experiments/search_prediction/search_prediction.py --summary

Each mount takes about 25–35 minutes of one core here (render, fine-tune, four evaluations of 104).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, ROOT, locked, machine, update_section
from vantage.fileio import write_json
from vantage.pipeline.config import RunConfig, load_config
from vantage.pipeline.jobs import BaseJob, CandidateJob, DemosJob, EvaluationJob
from vantage.viewpoints import Viewpoint

RESULT = RESULTS / "search_prediction.json"
CONFIG = ROOT / "configs" / "lift_cpu_table1.yaml"
LANDSCAPE = ROOT / "landscapes" / "lift_bc_cpu_v2.json"
RANKS = (0, 3, 6, 9, 11, 14, 17, 20)
SEARCH_SEED, HELD_OUT_SEED = 0, 1


def chosen_mounts() -> list[dict]:
    """The landscape's records at the chosen ranks of their counts (ties broken by the view)."""
    records = sorted(json.loads(LANDSCAPE.read_text())["views"], key=lambda r: (r["successes"], r["view"]))
    return [records[rank] for rank in RANKS]


def with_scenes(cfg: RunConfig, scenes: str) -> RunConfig:
    """``cfg`` under scene design ``scenes`` (the fine-tunes' keys do not depend on it)."""
    return cfg.model_copy(update={"evaluation": cfg.evaluation.model_copy(update={"scenes": scenes})})


def _stored() -> dict:
    return json.loads(RESULT.read_text()) if RESULT.exists() else {}


def _score(records: list[dict]) -> dict:
    """Counts and per-rollout outcomes of one evaluation over the objective's views."""
    return {
        "successes": sum(r["successes"] for r in records),
        "trials": sum(r["trials"] for r in records),
        "per_view": [{"view": r["view"], "successes": r["successes"], "trials": r["trials"],
                      "outcomes": [int(x["success"]) for x in sorted(r["rollouts"], key=lambda x: x["rollout"])]}
                     for r in records],
    }  # fmt: skip


def measure_mount(cfg: RunConfig, run_dir: str, base: str, d0: str, record: dict) -> dict:
    """Fine-tune at the mount, then every (design, seed) evaluation the comparison needs."""
    view = Viewpoint(*record["view"])
    started = time.perf_counter()
    policy = CandidateJob(cfg, run_dir, base, d0, (view,), objective=False).run()["policy"]
    cameras = tuple(cfg.evaluation.objective_views())
    rollouts = cfg.evaluation.rollouts
    scores: dict[str, dict] = {}
    for scenes in ("per_view", "shared"):
        for seed in (SEARCH_SEED, HELD_OUT_SEED):
            job = EvaluationJob(with_scenes(cfg, scenes), run_dir, policy, cameras, rollouts, seed, work_kind="measure")
            scores[f"{scenes}/seed{seed}"] = _score(job.run())
    scores["shared/seed0"]["landscape_successes"] = record["successes"]
    return {"view": record["view"], "scores": scores, "wall_s": round(time.perf_counter() - started, 1)}


def measure(args: argparse.Namespace) -> None:
    cfg = load_config(CONFIG)
    run_dir = str((ROOT / args.out).resolve())
    index, count = (int(x) for x in args.shard.split("/"))
    with locked(RESULT):  # one process records the demonstrations and D0; the other finds them
        d0 = DemosJob(cfg, run_dir).run()
        base = BaseJob(cfg, run_dir, d0).run()
    mounts = chosen_mounts()
    measured = 0
    for i, record in enumerate(mounts):
        key = f"{record['view'][0]:g},{record['view'][1]:g}"
        if i % count != index or key in _stored().get("mounts", {}):
            continue
        if args.mounts is not None and measured >= args.mounts:
            break
        measured += 1
        result = measure_mount(cfg, run_dir, base, d0, record)
        with locked(RESULT):
            stored = _stored()
            stored.setdefault("mounts", {})[key] = result
            stored.update(config=str(CONFIG.relative_to(ROOT)), landscape=str(LANDSCAPE.relative_to(ROOT)),
                          ranks=list(RANKS), machine=machine())  # fmt: skip
            write_json(RESULT, stored)
        scores = result["scores"]
        found = f"{scores['per_view/seed0']['successes']} → {scores['per_view/seed1']['successes']}"
        print(f"mount {key}: {found} per-view, {result['wall_s']:.0f} s", flush=True)


def spearman(xs: list[float], ys: list[float]) -> float:
    """Spearman's rank correlation (average ranks for ties)."""
    from scipy.stats import spearmanr

    return float(spearmanr(xs, ys).statistic)


def _counts(mounts: list[dict], key: str) -> list[int]:
    return [m["scores"][key]["successes"] for m in mounts]


def spearman_difference(mounts: list[dict], resamples: int = 5000, seed: int = 0) -> dict[str, float]:
    """Per-view minus shared Spearman correlation, with a 95% percentile bootstrap over mounts (resamples
    whose ranks are all tied, where a correlation is undefined, are left out)."""
    import numpy as np

    per_view = np.array([_counts(mounts, f"per_view/seed{s}") for s in (SEARCH_SEED, HELD_OUT_SEED)])
    shared = np.array([_counts(mounts, f"shared/seed{s}") for s in (SEARCH_SEED, HELD_OUT_SEED)])
    rng, diffs = np.random.default_rng(seed), []
    for _ in range(resamples):
        pick = rng.integers(0, len(mounts), len(mounts))
        a, b = per_view[:, pick], shared[:, pick]
        if min(len(set(row)) for row in (*a, *b)) > 1:
            diffs.append(spearman(*a) - spearman(*b))
    mean = spearman(*per_view) - spearman(*shared)
    low, high = np.percentile(diffs, [2.5, 97.5])
    return {"mean": mean, "low": float(low), "high": float(high), "resamples": len(diffs)}


def top_held_out_rank(mounts: list[dict], design: str) -> int:
    """Where the mount with the best search score (ties: the first) ranks on held-out scenes (1 = best)."""
    search, held = _counts(mounts, f"{design}/seed{SEARCH_SEED}"), _counts(mounts, f"{design}/seed{HELD_OUT_SEED}")
    top = search.index(max(search))
    return 1 + sum(h > held[top] for h in held)


def summary() -> str:
    stored = _stored()
    mounts = sorted(stored.get("mounts", {}).values(), key=lambda m: m["view"])
    rows, correlations = [], {}
    for m in mounts:
        s = m["scores"]
        counts = " | ".join(
            str(s[k]["successes"]) for k in ("shared/seed0", "shared/seed1", "per_view/seed0", "per_view/seed1")
        )
        rows.append(f"| ({m['view'][0]:g}, {m['view'][1]:g}) | {counts} |")
    for design in ("shared", "per_view"):
        if len(mounts) >= 3:
            search, held = (_counts(mounts, f"{design}/seed{s}") for s in (SEARCH_SEED, HELD_OUT_SEED))
            correlations[design] = spearman(search, held)
    stored["spearman"] = correlations
    if len(correlations) == 2:
        stored["spearman_difference"] = spearman_difference(mounts)
        stored["search_top_held_out_rank"] = {d: top_held_out_rank(mounts, d) for d in correlations}
    if RESULT.exists():
        write_json(RESULT, stored)
    same = sum(m["scores"]["shared/seed0"]["successes"] == m["scores"]["shared/seed0"]["landscape_successes"]
               for m in mounts)  # fmt: skip
    check_line = f"The shared-scene search counts equal the landscape's recorded ones at {same} of {len(mounts)}."
    corr = ", ".join(f"{d} scenes {r:+.2f}" for d, r in correlations.items()) or "not yet (fewer than 3 mounts)"
    if "spearman_difference" in stored:
        diff, ranks = stored["spearman_difference"], stored["search_top_held_out_rank"]
        corr += (f"; per-view minus shared {diff['mean']:+.2f}, 95% bootstrap interval over mounts "
                 f"[{diff['low']:+.2f}, {diff['high']:+.2f}]. The mount with the best search score ranks "
                 + ", ".join(f"{ranks[d]} of {len(mounts)} held out ({d})" for d in ranks))  # fmt: skip
    return "\n".join(
        [
            "## Evaluation: does the search's score predict the held-out one? (shared against per-view scenes)",
            "",
            f"{len(mounts)} of {len(RANKS)} mounts of `{LANDSCAPE.relative_to(ROOT)}` measured: π0 fine-tuned on",
            "D0 ∪ Dθ (the Lift table's settings), successes of 104 over the objective's 26 views × 4 on the",
            "search's scenes (seed 0) and on held-out ones (seed 1). Spearman rank correlation of search and",
            f"held-out counts over the mounts: {corr}. {check_line}",
            "",
            "| mount | shared, search | shared, held out | per-view, search | per-view, held out |",
            "|---|---:|---:|---:|---:|",
            *rows,
            "",
            "Reproduce: the commands at the top of `experiments/search_prediction/search_prediction.py` (results in "
            "`benchmarks/results/search_prediction.json`, every rollout's outcome kept).",
        ]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/search_prediction", help="the run folder")
    parser.add_argument("--shard", default="0/1", help="i/k: this process measures every k-th mount from the i-th")
    parser.add_argument("--mounts", type=int, help="measure at most this many mounts in this process, then stop")
    parser.add_argument("--summary", action="store_true", help="write the table into docs/benchmarks/evaluation.md")
    args = parser.parse_args()
    if args.summary:
        update_section("search_prediction", summary())
        return
    measure(args)


if __name__ == "__main__":
    main()
