"""MkDocs hook: the results tables of the documentation, generated from the results files at build time.

A page writes ``<!-- results-table: NAME -->`` where a table goes; the build replaces it with the
table made from ``benchmarks/results/NAME.json`` (a task's Table 1 and Table 2 side by side, or the
quickstart's columns), so a page never holds a number its results file does not. A marker naming a
file that does not exist, or one of an unknown shape, fails the build.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
MARKER = re.compile(r"<!-- results-table: ([a-z0-9_]+) -->")
#: Table headers of the columns a results file names by key
HEADERS = {
    "base": "base π0",
    "grid": "grid",
    "standard": "standard (random)",
    "vantage": "vantage",
    "vantage_composite": "vantage, composite",
    "vantage_paper": "vantage, paper settings",
    "vr1": "VR-1",
    "vr4": "VR-4",
    "vr8": "VR-8",
}
ROWS = {"over Θ": "over Θ", "dynamic": "moving camera", "default view": "default view"}


def _percent(cell: dict | None) -> str:
    return "–" if cell is None else f"{100 * cell['successes'] / cell['trials']:.1f}"


def task_table(results: dict) -> str:
    """Table 1's columns, then Table 2's VR columns, each row's success % with its rollouts."""
    t1, t2 = results["tables"]["table1"], results["tables"]["table2"]
    cells = {}
    for table in (t1, t2):
        for r, row in enumerate(table["rows"]):
            for c, column in enumerate(table["columns"]):
                cells.setdefault((row, column), table["cells"][r][c])
    columns = t1["columns"] + [c for c in t2["columns"] if c not in t1["columns"]]
    lines = ["| success % (held-out scenes) | " + " | ".join(HEADERS.get(c, c) for c in columns) + " |",
             "|---|" + "---:|" * len(columns)]  # fmt: skip
    for row in ("over Θ", "dynamic", "default view"):
        trials = next(cell["trials"] for c in columns if (cell := cells.get((row, c))) is not None)
        values = " | ".join(_percent(cells.get((row, c))) for c in columns)
        lines.append(f"| {ROWS[row]} ({trials} rollouts) | {values} |")
    return "\n".join(lines)


def _count(cell: dict | None) -> str:
    if cell is None:
        return "–"
    share, low, high = (100 * cell[k] for k in ("mean", "low", "high"))
    return f"{cell['successes']}/{cell['trials']} = {share:.1f}% [{low:.1f}, {high:.1f}]"


def quickstart_table(results: dict) -> str:
    """The quickstart's columns: views, success over Θ, under the moving camera and at the default view."""
    lines = ["| column | views of its fine-tune | over Θ | moving camera | default view | vs π0 over Θ, paired |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for column in results["columns"]:
        views = ", ".join(f"({h:g}, {v:g})" for h, v in column["views"])
        default = column["default"]
        lines.append(f"| {HEADERS.get(column['name'], column['name'])} | {views} | {_count(column['over_theta'])} "
                     f"| {_count(column['dynamic'])} | {default['successes']}/{default['trials']} "
                     f"| {_paired(column.get('vs_base_over_theta'))} |")  # fmt: skip
    return "\n".join(lines)


def _paired(diff: dict | None) -> str:
    if diff is None:
        return "–"
    return (f"{100 * diff['mean']:+.1f} [{100 * diff['low']:+.1f}, {100 * diff['high']:+.1f}], "
            f"p = {diff['p_value']:.2g}")  # fmt: skip


def table_of(name: str) -> str:
    """The table of ``benchmarks/results/<name>.json``."""
    path = RESULTS / f"{name}.json"
    if not path.exists():
        raise ValueError(f"results-table {name}: no results file {path.name} in benchmarks/results/")
    results = json.loads(path.read_text())
    if "tables" in results:
        return task_table(results)
    if "columns" in results:
        return quickstart_table(results)
    raise ValueError(f"results-table {name}: {path.name} holds neither tables nor columns")


def on_page_markdown(markdown: str, page, config, files) -> str:  # MkDocs' hook signature
    return MARKER.sub(lambda m: table_of(m.group(1)), markdown)
