"""The plans experiment over seeds: each column's cells per seed, their mean, and the paired difference
against VR-4 (and π0's default view) with Student's t interval over the seeds.

Reads the seeds' results files (``benchmarks/results/plans_lift_bc/seed<S>.json``, each one ``vantage run``
of ``experiments/plans_lift_bc/seed<S>.yaml``) and writes a Markdown table and ``summary.json`` beside them.
Within a seed every column met the same held-out scenes, so a seed's difference between two columns is
paired; the seeds are independent repeats, so the interval over seeds holds however each was drawn.

    .venv/bin/python experiments/plans_lift_bc/summarize.py [--results benchmarks/results/plans_lift_bc]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vantage.fileio import write_json
from vantage.intervals import over_repeats

ROOT = Path(__file__).resolve().parents[2]
ROWS = {"views": "over Θ", "dynamic": "moving camera", "default": "default view"}


def cells_of(results: dict) -> dict[str, dict[str, dict]]:
    """Column → row → {successes, trials} of one seed's results (π0 as ``base``; camera-plan columns too)."""
    columns = {"base": results["base"]["final"]}
    columns.update({s["name"]: s["final"] for s in results["strategies"] if s.get("final")})
    columns.update({p["name"]: p["final"] for p in results.get("plans", []) if p.get("final")})  # camera_plans
    return {name: {row: {"successes": f[row]["successes"], "trials": f[row]["trials"]} for row in ROWS}
            for name, f in columns.items()}  # fmt: skip


def cost_of(results: dict) -> dict[str, float]:
    """Column → the CPU-minutes its own jobs took in one seed (fine-tunes, their evaluations and renders)."""
    out = {
        s["name"]: s["budget"]["cpu_minutes"]
        for s in results["strategies"]
        if (s.get("budget") or {}).get("cpu_minutes")
    }
    out.update({p["name"]: p["cpu_minutes"] for p in results.get("plans", []) if p.get("cpu_minutes")})
    return out


def rate(cell: dict) -> float:
    return cell["successes"] / cell["trials"]


def summarize(per_seed: dict[int, dict[str, dict[str, dict]]], reference: str = "vr4",
              costs: dict[int, dict[str, float]] | None = None) -> dict:  # fmt: skip
    """Per column and row: the cells of the seeds that ran it, their mean rate, and the mean paired difference
    against ``reference`` and against π0 over the seeds that ran both, with its interval over those seeds (a
    column added after some seeds ran is summarized over the seeds it has, and says so in ``per_seed``)."""
    columns = list(dict.fromkeys(c for cells in per_seed.values() for c in cells))  # first seen first
    out: dict = {"seeds": sorted(per_seed), "reference": reference, "columns": {}}
    for column in columns:
        seeds = [s for s in sorted(per_seed) if column in per_seed[s]]
        rows = {}
        for row in ROWS:
            cells = {seed: per_seed[seed][column][row] for seed in seeds}
            entry: dict = {"per_seed": cells, "mean": sum(map(rate, cells.values())) / len(cells)}
            for against in (reference, "base"):
                paired = [s for s in seeds if against in per_seed[s]]
                if column == against or not paired:
                    continue
                diffs = [rate(per_seed[s][column][row]) - rate(per_seed[s][against][row]) for s in paired]
                entry[f"minus_{against}"] = over_repeats(diffs).as_dict() if len(diffs) > 1 else {"mean": diffs[0]}
            rows[row] = entry
        spent = {seed: (costs or {}).get(seed, {}).get(column) for seed in seeds}
        if any(v is not None for v in spent.values()):
            rows["cpu_minutes"] = {seed: v for seed, v in spent.items() if v is not None}
        out["columns"][column] = rows
    return out


def markdown(summary: dict) -> str:
    """One row per column: the mean over seeds of each row, each seed's count, and the differences."""
    ref = summary["reference"]
    seeds = summary["seeds"]
    lines = [
        f"| column | over Θ, mean of its seeds (of {len(seeds)}) | per seed | − {ref} over Θ (points, t over seeds) "
        "| moving camera | default view | − π0 at the default view | CPU-minutes, mean |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for column, rows in summary["columns"].items():
        views = rows["views"]
        per_seed = ", ".join(f"s{seed}: {c['successes']}/{c['trials']}" for seed, c in views["per_seed"].items())
        lines.append(
            f"| {column} | {100 * views['mean']:.1f}% | {per_seed} | {_difference(views.get(f'minus_{ref}'))} "
            f"| {100 * rows['dynamic']['mean']:.1f}% | {100 * rows['default']['mean']:.1f}% "
            f"| {_difference(rows['default'].get('minus_base'))} | {_minutes(rows.get('cpu_minutes'))} |"
        )
    return "\n".join(lines)


def _minutes(spent: dict | None) -> str:
    return "–" if not spent else f"{sum(spent.values()) / len(spent):.0f}"


def _difference(interval: dict | None) -> str:
    if interval is None:
        return "–"
    if "low" not in interval:
        return f"{100 * interval['mean']:+.1f} (one seed)"
    return f"{100 * interval['mean']:+.1f} [{100 * interval['low']:+.1f}, {100 * interval['high']:+.1f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(ROOT / "benchmarks/results/plans_lift_bc"), help="seed<S>.json files")
    parser.add_argument("--reference", default="vr4")
    args = parser.parse_args()
    folder = Path(args.results)
    results = {int(p.stem.removeprefix("seed")): json.loads(p.read_text()) for p in sorted(folder.glob("seed*.json"))}
    if not results:
        raise SystemExit(f"summarize.py: no seed<S>.json in {folder}")
    per_seed = {seed: cells_of(r) for seed, r in results.items()}
    summary = summarize(per_seed, args.reference, {seed: cost_of(r) for seed, r in results.items()})
    write_json(folder / "summary.json", summary)
    print(markdown(summary))


if __name__ == "__main__":
    main()
