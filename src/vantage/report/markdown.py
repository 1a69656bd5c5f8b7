"""The results' tables as Markdown (for a terminal, a README or BENCHMARKS.md)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from vantage.report.notes import table_absence
from vantage.report.tables import best_columns, format_cell

Record = Mapping[str, Any]


def _md(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _markdown_table(table: Record) -> list[str]:
    columns = list(table.get("columns") or [])
    lines = ["| " + " | ".join(["", *map(_md, columns)]) + " |", "|---|" + "---:|" * len(columns)]
    for label, cells in zip(table.get("rows") or [], table.get("cells") or [], strict=False):
        best = best_columns(cells)
        texts = [f"**{format_cell(c)}**" if j in best else format_cell(c) for j, c in enumerate(cells)]
        lines.append("| " + " | ".join([_md(label), *texts]) + " |")
    return lines


def tables_markdown(results: Record) -> str:
    """Tables 1 and 2 as GitHub markdown (success %, mean [95% interval], best of a row in bold)."""
    tables = results.get("tables") or {}
    out: list[str] = []
    for key, label in (("table1", "Table 1"), ("table2", "Table 2")):
        table = tables.get(key)
        if not table:
            out += [f"*{table_absence(results, key)}*", ""]
            continue
        out += [
            f"**{label}.** {_md(table.get('title', ''))} (success %, mean [95% Wilson interval])",
            "",
            *_markdown_table(table),
            "",
        ]
    return "\n".join(out).rstrip() + "\n"
