"""The default view kept, over seeds: each fine-tune variant's loss at the default view and its cost over Θ.

Reads every results file of the experiment (``experiments/default_view_kept/results*.json``, one per column and
seed, each written by ``default_view_kept.py``) and writes ``summary.json`` beside them and a Markdown table
to stdout. For each column (``vr4``, ``uniform_200x1``) and each variant, and for the column's own fine-tune:
the default view against π0, over Θ against π0 and against the column's own fine-tune, and under the moving
camera against the column's own fine-tune. Within a seed both
met the same scenes, so a difference is paired there (the interval of the rollouts' design); with two or
more seeds the interval is Student's t over the seeds' differences.

Target (the collection-plans issue): the default view within 5 points of π0 (``holds``: the mean loss is at
most 5 points; ``shown``: the interval's lower end is above −5 points too), while over Θ the variant keeps
the column's gain (its difference from the column's own fine-tune).

    .venv/bin/python experiments/default_view_kept/summarize.py [--results experiments/default_view_kept]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vantage.fileio import write_json
from vantage.intervals import over_repeats

HERE = Path(__file__).resolve().parent
DEFAULT_LOSS_TARGET = 0.05


def rate(cell: dict) -> float:
    return cell["successes"] / cell["trials"]


def difference(values: dict[int, float], paired: dict[int, dict]) -> dict:
    """The mean difference over seeds with Student's t (two or more seeds), else one seed's paired interval."""
    if len(values) > 1:
        return over_repeats(list(values.values())).as_dict()
    (seed,) = values
    within = paired.get(seed) or {}
    return {key: within[key] for key in ("mean", "low", "high") if key in within} or {"mean": values[seed]}


def fine_tune_row(cells: dict[int, dict], bases: dict[int, dict], owns: dict[int, dict]) -> dict:
    """One fine-tune (a variant, or the column's own) over its seeds: counts, differences, the target."""
    row: dict = {"seeds": sorted(cells)}
    for condition in ("default", "views", "dynamic"):
        row[condition] = {s: {k: c["final"][condition][k] for k in ("successes", "trials")} for s, c in cells.items()}
        minus_pi0 = {s: rate(c["final"][condition]) - rate(bases[s][condition]) for s, c in cells.items()}
        paired = {s: (c["final"].get("vs_base") or {}).get(condition) for s, c in cells.items()}
        row[f"{condition}_minus_pi0"] = difference(minus_pi0, paired)
    for condition in ("views", "dynamic") if owns else ():
        minus_own = {s: rate(c["final"][condition]) - rate(owns[s][condition]) for s, c in cells.items()}
        paired = {s: (c.get("vs_column") or {}).get(condition) for s, c in cells.items()}
        row[f"{condition}_minus_own"] = difference(minus_own, paired)
    loss = row["default_minus_pi0"]
    row["default_target"] = {
        "holds": loss["mean"] >= -DEFAULT_LOSS_TARGET,
        "shown": "low" in loss and loss["low"] >= -DEFAULT_LOSS_TARGET,
    }
    return row


def summarize(records: list[dict]) -> dict:
    """Column → {own, variants → variant → row}, each row over the seeds that have it."""
    by_column: dict[str, dict[int, dict]] = {}
    for record in records:
        by_column.setdefault(record["column"], {})[int(record["seed"])] = record
    out: dict = {"columns": {}}
    for column, seeds in sorted(by_column.items()):
        bases = {s: r["base"] for s, r in seeds.items()}
        owns = {s: r["own"] for s, r in seeds.items()}
        own = fine_tune_row({s: {"final": o} for s, o in owns.items()}, bases, {})
        variants = {}
        for variant in dict.fromkeys(v for r in seeds.values() for v in r["variants"]):
            cells = {s: r["variants"][variant] for s, r in sorted(seeds.items()) if variant in r["variants"]}
            variants[variant] = fine_tune_row(cells, bases, owns)
        pi0 = {s: {k: b["default"][k] for k in ("successes", "trials")} for s, b in sorted(bases.items())}
        out["columns"][column] = {"seeds": sorted(seeds), "pi0_default": pi0, "own": own, "variants": variants}
    return out


def _points(entry: dict) -> str:
    text = f"{100 * entry['mean']:+.1f}"
    text += f" [{100 * entry['low']:+.1f}, {100 * entry['high']:+.1f}]" if "low" in entry else ""
    return text.replace("-", "−")  # the documentation's minus sign


def _counts(cells: dict) -> str:
    return " / ".join(str(c["successes"]) for _, c in sorted(cells.items()))


def markdown(summary: dict) -> str:
    lines = []
    for column, entry in summary["columns"].items():
        pi0 = " / ".join(str(c["successes"]) for c in entry["pi0_default"].values())
        lines += [f"### {column} (seeds {', '.join(map(str, entry['seeds']))}; π0 at the default view: {pi0} of 50)",
                  "", "| fine-tune | default view | − π0 | over Θ | − π0 | − own fine-tune | moving camera − own "
                  "| within 5 points |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for name, row in [("own (the column's)", entry["own"]), *entry["variants"].items()]:
            target = (
                "shown" if row["default_target"]["shown"] else "mean only" if row["default_target"]["holds"] else "no"
            )
            own = [_points(row[k]) if k in row else "—" for k in ("views_minus_own", "dynamic_minus_own")]
            cells = [f"`{name}`", _counts(row["default"]), _points(row["default_minus_pi0"]), _counts(row["views"]),
                     _points(row["views_minus_pi0"]), *own, target]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(HERE), help="the folder of the results files")
    args = parser.parse_args()
    folder = Path(args.results)
    records = [json.loads(p.read_text()) for p in sorted(folder.glob("results*.json"))]
    if not records:
        raise SystemExit(f"summarize.py: no results*.json in {folder}: run the experiment first")
    summary = summarize(records)
    write_json(folder / "summary.json", summary)
    print(markdown(summary))


if __name__ == "__main__":
    main()
