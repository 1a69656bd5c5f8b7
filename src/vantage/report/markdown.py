"""The results' tables as Markdown (for a terminal, a README or the benchmark pages, docs/benchmarks/)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from vantage.pipeline.run_results import ResultTable, RunResults
from vantage.report.notes import table_absence
from vantage.report.tables import best_columns, finetune_count, format_cell, seed_caption, seed_table


def _md(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _markdown_table(table: ResultTable) -> list[str]:
    columns = table.columns
    lines = ["| " + " | ".join(["", *map(_md, columns)]) + " |", "|---|" + "---:|" * len(columns)]
    for label, cells in zip(table.rows, table.cells, strict=False):
        best = best_columns(cells)
        texts = [f"**{format_cell(c)}**" if j in best else format_cell(c) for j, c in enumerate(cells)]
        lines.append("| " + " | ".join([_md(label), *texts]) + " |")
    return lines


def tables_markdown(results: RunResults | Mapping[str, Any]) -> str:
    """Tables 1 and 2 as GitHub markdown (success %, mean [95% interval], best of a row in bold)."""
    results = RunResults.of(results)
    out: list[str] = []
    for key, label in (("table1", "Table 1"), ("table2", "Table 2")):
        table = results.tables.get(key)
        if not table:
            out += [f"*{table_absence(results, key)}*", ""]
            continue
        out += [
            f"**{label}.** {_md(table.title)} (success %, mean [95% Wilson interval])",
            "",
            *_markdown_table(table),
            "",
        ]
    chosen = [f"{s.name} by {(s.selection or 'best_observed').replace('_', ' ')}" for s in results.strategies if s.best]
    if chosen and any(results.tables.get(key) for key in ("table1", "table2")):
        out += [f"Each strategy's selection (the fine-tune its column evaluates): {', '.join(chosen)}.", ""]
    if results.seeds is not None and results.seeds.columns:
        header, rows = seed_table(results.seeds)
        out += [
            f"**Across seeds.** {seed_caption(results.seeds)}",
            "",
            "| " + " | ".join(map(_md, header)) + " |",
            "|---|" + "---:|" * (len(header) - 1),
        ]
        out += ["| " + " | ".join(map(_md, row)) + " |" for row in rows] + [""]
    budgets = [(s.name, s.budget) for s in results.strategies if s.budget is not None]
    if budgets:
        out += [
            "| strategy | fine-tunes | views recorded | demos recorded | CPU minutes |",
            "|---|---:|---:|---:|---:|",
        ]
        out += [f"| {_md(name)} | {finetune_count(b)} | {b.views} | {_dash(b.demos)} | {_dash(b.cpu_minutes)} |"
                for name, b in budgets]  # fmt: skip
        if any(b.recorded for _, b in budgets):
            out.append("(recorded: fine-tunes whose counts came from the recorded landscape, `study.recorded`; "
                       "their CPU time was spent recording it and is not in the CPU minutes)")  # fmt: skip
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def _dash(value: object) -> str:
    return "–" if value is None else str(value)
