"""The plans experiment over seeds: each column's cells per seed, their mean, and the paired difference
against VR-4 (and π0's default view) with Student's t interval over the seeds.

Reads the seeds' results files (``benchmarks/results/plans_lift_bc/seed<S>.json``, each one ``vantage run``
of ``experiments/plans_lift_bc/seed<S>.yaml``) and writes a Markdown table and ``summary.json`` beside them, and
the picture of each column's rate per seed (``docs/plans_over_seeds.png``).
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
    """Column → row → {successes, trials} of one seed's results (π0 as ``base``; camera-plan columns too), from
    a run's ``results.json`` or from the camera_plans experiment's results (its ``arms``)."""
    base = results["base"]
    columns = {"base": base.get("final", base)}  # a run's π0 column, or the camera_plans experiment's π0 final
    columns.update({s["name"]: s["final"] for s in results.get("strategies", []) if s.get("final")})
    columns.update({p["name"]: p["final"] for p in results.get("plans", []) if p.get("final")})  # camera_plans
    columns.update({name: arm["final"] for name, arm in results.get("arms", {}).items() if arm.get("final")})
    return {name: {row: {"successes": f[row]["successes"], "trials": f[row]["trials"]} for row in ROWS}
            for name, f in columns.items()}  # fmt: skip


def cost_of(results: dict) -> dict[str, float]:
    """Column → the CPU-minutes its own jobs took in one seed (fine-tunes, their evaluations and renders)."""
    out = {
        s["name"]: s["budget"]["cpu_minutes"]
        for s in results.get("strategies", [])
        if (s.get("budget") or {}).get("cpu_minutes")
    }
    out.update({p["name"]: p["cpu_minutes"] for p in results.get("plans", []) if p.get("cpu_minutes")})
    return out


def results_by_seed(folder: Path) -> dict[int, list[dict]]:
    """Seed → its results files: ``seed<S>.json`` first, then ``seed<S>_<what>.json`` (columns added to that
    seed by a later run of the same keys, e.g. ``seed0_added.yaml``'s)."""
    out: dict[int, list[tuple[str, dict]]] = {}
    for path in folder.glob("seed*.json"):
        seed, _, added = path.stem.removeprefix("seed").partition("_")
        out.setdefault(int(seed), []).append((added, json.loads(path.read_text())))
    return {seed: [r for _, r in sorted(files, key=lambda f: f[0])] for seed, files in sorted(out.items())}


def merged(parts) -> dict:
    """One seed's columns from several results files: a column already given keeps the first file's cells."""
    out: dict = {}
    for part in parts:
        out.update({k: v for k, v in part.items() if k not in out})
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


LABELS = {"base": "π0", "vr4": "VR-4", "grid4": "grid-4", "cover4": "cover-4", "plansearch4": "plan search",
          "uniform_200x1": "uniform 200×1", "stair_50x4": "stair 50×4"}  # fmt: skip


def figure(summary: dict, path: Path) -> Path:
    """Over Θ and at the default view: each column's rate per seed (dots, by seed) and its mean over them."""
    from matplotlib.figure import Figure

    from vantage.report.figures.common import save_figure

    columns = list(summary["columns"])
    fig = Figure(figsize=(1.2 + 1.05 * len(columns), 3.4), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    seeds = summary["seeds"]
    for ax, (row, title) in zip(axes, (("views", "over Θ (26 views × 4, held-out scenes)"),
                                       ("default", "default view (× 50)")), strict=True):  # fmt: skip
        for x, column in enumerate(columns):
            entry = summary["columns"][column][row]
            for k, seed in enumerate(seeds):
                cell = entry["per_seed"].get(seed) or entry["per_seed"].get(str(seed))
                if cell is not None:
                    ax.scatter(x + 0.12 * (k - (len(seeds) - 1) / 2), rate(cell), s=18, color=f"C{k}",
                               label=f"seed {seed}" if x == 0 else None, zorder=3)  # fmt: skip
            ax.hlines(entry["mean"], x - 0.3, x + 0.3, color="black", linewidth=1.5, zorder=2)
        ax.set_xticks(range(len(columns)), [LABELS.get(c, c) for c in columns], rotation=30, ha="right")
        ax.set_title(title, fontsize=9)
        ax.set_ylim(0, 1)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("success rate (bar: mean over seeds)")
    axes[0].legend(fontsize=7, loc="upper left")
    return save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(ROOT / "benchmarks/results/plans_lift_bc"), help="seed<S>.json files")
    parser.add_argument("--reference", default="vr4")
    parser.add_argument("--figure", help="the picture's PNG path (default: docs/plans_over_seeds.png for the BC "
                        "results, none for another folder, whose picture would otherwise replace BC's)")  # fmt: skip
    args = parser.parse_args()
    folder = Path(args.results)
    results = results_by_seed(folder)
    if not results:
        raise SystemExit(f"summarize.py: no seed<S>.json in {folder}")
    per_seed = {seed: merged(cells_of(r) for r in files) for seed, files in results.items()}
    costs = {seed: merged(cost_of(r) for r in files) for seed, files in results.items()}
    summary = summarize(per_seed, args.reference, costs)
    write_json(folder / "summary.json", summary)
    default_folder = folder.resolve() == (ROOT / "benchmarks/results/plans_lift_bc").resolve()
    if args.figure or default_folder:
        figure(summary, Path(args.figure or ROOT / "docs/plans_over_seeds.png"))
    print(markdown(summary))


if __name__ == "__main__":
    main()
