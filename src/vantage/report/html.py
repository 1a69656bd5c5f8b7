"""The run report: one self-contained HTML page with its PNG figures, built from ``results.json``.

``write_report`` renders what the results hold and lists what they do not (a run still in progress,
a strategy without a GP, a final evaluation not done yet), so a report can be written at any time.
Every piece of text from the results is HTML-escaped; the page has inline CSS, relative ``<img>``
links to the PNGs beside it, no scripts and no external assets.
"""

from __future__ import annotations

import html
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from vantage.fileio import atomic_path
from vantage.optim.strategies import known_strategy, strategy_class, table_strategies
from vantage.pipeline.results import load_results  # noqa: F401 - the report's entry point reads results with it
from vantage.report import figures

REPORT_DIR = "report"
REPORT_FILE = "report.html"
SUCCESS_MAP = "success_map.png"
PROGRESSION = "bo_progression.png"
CONVERGENCE = "convergence.png"
BASE_LABEL = "base π0"

Record = Mapping[str, Any]


# --------------------------------------------------------------------------- formatting


class _Html(str):
    """Text that already is HTML, so :func:`_e` leaves it alone."""


def _e(text: object) -> str:
    return text if isinstance(text, _Html) else html.escape(str(text))


def cell_mean(cell: Record | None) -> float | None:
    """A CELL's mean success in [0, 1] (``mean``, else successes/trials); None when missing."""
    return figures.stored_rate(cell, "mean") if cell else None


def format_cell(cell: Record | None) -> str:
    """A table cell in percent with one decimal: "mean [low, high]" (the 95% interval), e.g. "25.0 [15.2, 38.2]".

    Results written before the Wilson interval carry a half-width ``ci95`` instead: "58.0 ± 13.7".
    "—" when missing.
    """
    mean = cell_mean(cell)
    if mean is None:
        return "—"
    low, high, ci = (_finite(cell, key) for key in ("low", "high", "ci95"))
    if low is not None and high is not None:
        return f"{100 * mean:.1f} [{100 * low:.1f}, {100 * high:.1f}]"
    if ci is None:
        return f"{100 * mean:.1f}"
    return f"{100 * mean:.1f} ± {100 * ci:.1f}"


def _finite(record: Record | None, key: str) -> float | None:
    """``record[key]`` as a finite float; None when missing, None or not finite."""
    value = record.get(key) if record else None
    if value is None or not math.isfinite(float(value)):
        return None
    return float(value)


def _best_columns(row: Sequence[Record | None]) -> set[int]:
    """Columns holding the highest mean of a row (as printed), when the row has at least two numbers."""
    means = {i: round(100 * m, 1) for i, c in enumerate(row) if (m := cell_mean(c)) is not None}
    if len(means) < 2:
        return set()
    top = max(means.values())
    return {i for i, m in means.items() if m == top}


def format_views(views: Sequence[Sequence[float]] | None) -> str:
    """Views as "(30, 15)" or "(30, 15), (−45, 0.5)": at most one decimal, enough for a camera mount."""
    return ", ".join(f"({_degrees(h)}, {_degrees(v)})" for h, v in views or []) or "—"


def _degrees(value: float) -> str:
    return f"{round(float(value), 1):g}"


def format_duration(seconds: float | None) -> str:
    """A wall time as "12.3 s", "4 min 05 s" or "2 h 03 min"; "not recorded" when None."""
    if seconds is None or not math.isfinite(float(seconds)):
        return "not recorded"
    seconds = float(seconds)
    if seconds < 60:
        return f"{seconds:.1f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"


def _rate_text(trial: Record) -> str:
    rate = figures.trial_rate(trial)
    return "—" if rate is None else f"{100 * rate:.1f}"


def _counts(trial: Record) -> str:
    s, n = trial.get("successes"), trial.get("trials")
    return "—" if s is None or n is None else f"{s}/{n}"


# --------------------------------------------------------------------------- what is missing


def _table_needs(key: str) -> tuple[str, ...]:
    """The strategies whose presence makes a table expected: any of Table 1's, a grouped one of Table 2's."""
    names = table_strategies(key)
    return names if key == "table1" else tuple(n for n in names if strategy_class(n).grouped)


def _has_surrogate(strat: Record) -> bool:
    cls = known_strategy(strat.get("strategy"))
    return cls is not None and cls.surrogate


def table_absence(results: Record, key: str) -> str:
    """Why a table is missing: the run has none of its strategies, or it is not finished yet."""
    label = "Table 1" if key == "table1" else "Table 2"
    kinds = {s.get("strategy") for s in results.get("strategies") or []}
    if results.get("strategies") and not kinds & set(_table_needs(key)):
        wanted = " / ".join(_table_needs(key))
        return f"{label} needs a {wanted} strategy in the run (add one to `compare`)."
    return f"{label} is not in the results yet (it is built once the final evaluations are done)."


def missing_parts(results: Record) -> list[str]:
    """One sentence per part of a full report that these results do not (yet) have."""
    notes: list[str] = []
    if results.get("wall_seconds") is None:
        notes.append("Wall time is not recorded: the run may still be in progress.")
    if not (results.get("base") or {}).get("final"):
        notes.append(f"The {BASE_LABEL} policy has no final evaluation yet.")
    for strat in results.get("strategies") or []:
        notes += _strategy_gaps(strat)
    tables = results.get("tables") or {}
    for key in ("table1", "table2"):
        if not tables.get(key):
            notes.append(table_absence(results, key))
    if not results.get("strategies"):
        notes.append("The results hold no strategies: no trials, progression or convergence to show.")
    elif not any(_has_surrogate(s) or _usable_snapshots(s) for s in results["strategies"]):
        notes.append("No GP snapshots: no strategy of this run fits a GP, so there are no GP-round figures.")
    if not _success_panels(results):
        notes.append("No per-view final results: the success map over Θ is omitted.")
    if not results.get("config"):
        notes.append("The run config is not recorded.")
    return notes


def _strategy_gaps(strat: Record) -> list[str]:
    name = strat.get("name", "?")
    trials = strat.get("trials") or []
    notes = []
    if not trials:
        notes.append(f"Strategy {name} has no trials yet.")
    for state, what in (("pending", "still pending"), ("failed", "failed")):
        count = sum(1 for t in trials if t.get("state") == state)
        if count:
            notes.append(f"Strategy {name}: {count} trial{'s' * (count != 1)} {what}.")
    if trials and not strat.get("best"):
        notes.append(f"Strategy {name} has no best trial yet.")
    if not strat.get("final"):
        notes.append(f"Strategy {name} has no final evaluation of its best trial yet.")
    if _has_surrogate(strat) and not _usable_snapshots(strat):
        notes.append(f"Strategy {name} has no usable GP snapshots yet.")
    return notes


def _usable_snapshots(strat: Record) -> list[Record]:
    return [s for s in strat.get("snapshots") or [] if figures.snapshot_arrays(s) is not None]


# --------------------------------------------------------------------------- figures


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40] or "strategy"


def _success_panels(results: Record) -> dict[str, list[Record]]:
    """Panel label → per-view list: base π0 first, then each strategy's selected policy."""
    panels: dict[str, list[Record]] = {}
    base = (results.get("base") or {}).get("final") or {}
    if base.get("per_view"):
        panels[BASE_LABEL] = base["per_view"]
    for strat in results.get("strategies") or []:
        final = strat.get("final") or {}
        if not final.get("per_view"):
            continue
        views = figures.trial_views(strat.get("best") or {})
        where = f"best view {format_views(views)}" if len(views) == 1 else f"{len(views)} views" if views else "best"
        label = f"{strat.get('name', '?')}, {where}"
        while label in panels:
            label += "'"
        panels[label] = final["per_view"]
    return panels


def _base_rate(results: Record) -> float | None:
    return cell_mean(((results.get("base") or {}).get("final") or {}).get("views"))


class FigureEntry(NamedTuple):
    """A written figure: its file name beside report.html, a heading and a one-line caption."""

    file: str
    heading: str
    caption: str


_CAPTIONS = {
    SUCCESS_MAP: (
        "Success over Θ",
        "Success rate over the final views on the viewing hemisphere (centre: default view, top: overhead), "
        "per policy; dots are the measured views, colour between them is interpolated.",
    ),
    PROGRESSION: (
        "Views evaluated",
        "Every fine-tune's view(s), coloured by success on the evaluation views and sized by round; "
        "star: best trial, square: default view (0, 0).",
    ),
    CONVERGENCE: (
        "Convergence",
        "Best success rate so far against completed fine-tunes; dashed: base π0 on the final views.",
    ),
}
_GP_CAPTION = (
    "GP posterior mean and std of success per round (fitted before the round's suggestions); "
    "dots: views observed before it, red circles: views proposed in it."
)


def _gp_file_names(strategies: Sequence[Record]) -> list[str]:
    """One distinct, file-system-safe ``gp_rounds_<name>.png`` per strategy."""
    used: set[str] = set()
    names = []
    for strat in strategies:
        slug = _slug(str(strat.get("name", "")))
        while slug in used:
            slug += "-x"
        used.add(slug)
        names.append(f"gp_rounds_{slug}.png")
    return names


def write_figures(results: Record, out_dir: Path) -> list[FigureEntry]:
    """Write the report's PNGs into ``out_dir``, only those the results have data for."""
    out: list[FigureEntry] = []
    strategies = list(results.get("strategies") or [])
    if panels := _success_panels(results):
        figures.success_map(panels, out_dir / SUCCESS_MAP)
        out.append(FigureEntry(SUCCESS_MAP, *_CAPTIONS[SUCCESS_MAP]))
    if strategies:
        figures.bo_progression_grid(strategies, out_dir / PROGRESSION)
        out.append(FigureEntry(PROGRESSION, *_CAPTIONS[PROGRESSION]))
        figures.convergence(strategies, out_dir / CONVERGENCE, base_rate=_base_rate(results))
        out.append(FigureEntry(CONVERGENCE, *_CAPTIONS[CONVERGENCE]))
    for strat, name in zip(strategies, _gp_file_names(strategies), strict=True):
        if snaps := _usable_snapshots(strat):
            label = str(strat.get("name", "?"))
            figures.gp_rounds(
                snaps, strat.get("trials") or [], out_dir / name, title=f"{label}: GP posterior per round"
            )
            out.append(FigureEntry(name, f"GP rounds: {label}", _GP_CAPTION))
    return out


# --------------------------------------------------------------------------- HTML pieces


def _table(header: Sequence[object], rows: Sequence[Sequence[object]], cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join(
        "<tr>"
        + "".join(f"<{'th' if j == 0 else 'td'}>{_e(c)}</{'th' if j == 0 else 'td'}>" for j, c in enumerate(row))
        + "</tr>"
        for row in rows
    )
    return f'<table class="{_e(cls)}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _result_table(table: Record) -> str:
    """Table 1 / 2: cells "mean [95% interval]" in percent, the best of each row in bold, counts in the tooltip."""
    rows = []
    for label, cells in zip(table.get("rows") or [], table.get("cells") or [], strict=False):
        best = _best_columns(cells)
        out: list[object] = [label]
        for j, cell in enumerate(cells):
            text = _e(format_cell(cell))
            tip = (
                f' title="{_e(cell.get("successes"))}/{_e(cell["trials"])} successes"'
                if cell and "trials" in cell
                else ""
            )
            out.append(_Html(f"<span{tip}>{f'<strong>{text}</strong>' if j in best else text}</span>"))
        rows.append(out)
    return _table(["", *(table.get("columns") or [])], rows, cls="results")


def _tables_section(results: Record) -> str:
    parts = [
        "<h2>Tables</h2>",
        '<p class="hint">Success rate in %, mean over cameras [95% Wilson interval]; bold: best of the row.</p>',
    ]
    tables = results.get("tables") or {}
    for key, label in (("table1", "Table 1"), ("table2", "Table 2")):
        table = tables.get(key)
        if not table:
            parts.append(f'<h3>{label}</h3><p class="missing">{_e(table_absence(results, key))}</p>')
            continue
        parts.append(f"<h3>{label}: {_e(table.get('title', ''))}</h3>{_result_table(table)}")
    return "\n".join(parts)


def _summary_section(results: Record) -> str:
    rows: list[list[object]] = []
    base = results.get("base") or {}
    bf = base.get("final") or {}
    rows.append(
        [
            BASE_LABEL,
            "—",
            "—",
            "(0, 0)",
            "—",
            format_cell(bf.get("default")),
            format_cell(bf.get("views")),
            format_cell(bf.get("dynamic")),
        ]
    )
    for strat in results.get("strategies") or []:
        trials = strat.get("trials") or []
        done = sum(1 for t in trials if t.get("state") == "done")
        best = strat.get("best") or {}
        final = strat.get("final") or {}
        rows.append(
            [
                strat.get("name", "?"),
                strat.get("strategy", "?"),
                f"{done}/{len(trials)}",
                format_views(best.get("views")),
                _rate_text(best) if best else "—",
                format_cell(final.get("default")),
                format_cell(final.get("views")),
                format_cell(final.get("dynamic")),
            ]
        )
    header = [
        "policy",
        "strategy",
        "fine-tunes done",
        "best view(s)",
        "best rate (search, %)",
        "default (%)",
        "Θ final views (%)",
        "dynamic (%)",
    ]
    return "<h2>Summary</h2>\n" + _table(header, rows, cls="summary")


def _figures_section(figs: Sequence[FigureEntry]) -> str:
    if not figs:
        return '<h2>Figures</h2><p class="missing">No figures: the results hold no trials or evaluations yet.</p>'
    items = [
        f'<figure><h3>{_e(head)}</h3><img src="{_e(name)}" alt="{_e(head)}"><figcaption>{_e(cap)}</figcaption></figure>'
        for name, head, cap in figs
    ]
    return "<h2>Figures</h2>\n" + "\n".join(items)


def _trials_section(results: Record) -> str:
    parts = ["<h2>Trials</h2>"]
    for strat in results.get("strategies") or []:
        trials = strat.get("trials") or []
        parts.append(f"<h3>{_e(strat.get('name', '?'))} <small>({_e(strat.get('strategy', '?'))})</small></h3>")
        if not trials:
            parts.append('<p class="missing">No trials yet.</p>')
            continue
        best_id = (strat.get("best") or {}).get("id")
        rows = [
            [
                f"{t.get('id', '?')}{' ★' if best_id is not None and t.get('id') == best_id else ''}",
                t.get("round", "—"),
                format_views(t.get("views")),
                t.get("state", "?"),
                _counts(t),
                _rate_text(t),
            ]
            for t in trials
        ]
        parts.append(_table(["id", "round", "view(s) (h, v)", "state", "successes/trials", "rate (%)"], rows, "trials"))
    if len(parts) == 1:
        parts.append('<p class="missing">No strategies in the results.</p>')
    return "\n".join(parts)


def _paths_section(results: Record) -> str:
    """Per-path success under a moving camera, one column per evaluated policy."""
    finals = [(BASE_LABEL, (results.get("base") or {}).get("final"))]
    finals += [(str(s.get("name", "?")), s.get("final")) for s in results.get("strategies") or []]
    finals = [(name, f) for name, f in finals if f and f.get("per_path")]
    if not finals:
        return ""
    paths = list(dict.fromkeys(str(p.get("path", "?")) for _, f in finals for p in f["per_path"]))
    lookup = {(name, str(p.get("path", "?"))): _counts(p) for name, f in finals for p in f["per_path"]}
    rows = [[path, *(lookup.get((name, path), "—") for name, _ in finals)] for path in paths]
    return "<h3>Moving camera, per path (successes/trials)</h3>\n" + _table(["path", *(n for n, _ in finals)], rows)


def _evaluation_section(results: Record) -> str:
    ev = results.get("evaluation") or {}
    views, final_views = ev.get("views") or [], ev.get("final_views") or []
    items = [
        f"search objective: mean success over {len(views)} views × {_e(ev.get('rollouts', '?'))} rollouts",
        f"final evaluation: {len(final_views)} views × {_e(ev.get('final_rollouts', '?'))} rollouts",
        f"moving-camera paths: {_e(', '.join(map(str, ev.get('paths') or [])) or 'none')}",
    ]
    lists = "".join(
        f"<details><summary>{_e(label)} ({len(vs)})</summary><p class='views'>{_e(format_views(vs))}</p></details>"
        for label, vs in (("search views", views), ("final views", final_views))
        if vs
    )
    body = "<ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>" + lists
    return "<h2>Evaluation</h2>\n" + body + _paths_section(results)


def _config_section(results: Record) -> str:
    config = results.get("config")
    if not config:
        return '<h2>Config</h2><p class="missing">The run config is not recorded.</p>'
    try:
        text = yaml.safe_dump(config, sort_keys=False, allow_unicode=True, default_flow_style=None, width=110)
    except yaml.YAMLError:
        text = json.dumps(config, indent=2, default=str)
    return f"<h2>Config</h2>\n<details><summary>resolved run config</summary><pre>{_e(text)}</pre></details>"


def _header(results: Record) -> str:
    base = results.get("base") or {}
    meta = [
        ("task", results.get("task", "?")),
        ("created", results.get("created", "?")),
        ("wall time", format_duration(results.get("wall_seconds"))),
        ("base policy", base.get("policy", "?")),
    ]
    items = "".join(f"<li><b>{_e(k)}</b> {_e(v)}</li>" for k, v in meta)
    return f"<h1>Vantage run: {_e(results.get('name', '(unnamed)'))}</h1>\n<ul class='meta'>{items}</ul>"


def _notes(notes: Sequence[str]) -> str:
    if not notes:
        return ""
    items = "".join(f"<li>{_e(n)}</li>" for n in notes)
    return f'<section class="notes"><h2>Incomplete or missing in these results</h2><ul>{items}</ul></section>'


_CSS = (Path(__file__).with_name("page.css")).read_text(encoding="utf-8")  # inlined into every page


def render_html(results: Record, figs: Sequence[FigureEntry]) -> str:
    """The report page for ``results`` with the already written figures ``figs``."""
    sections = [
        _header(results),
        _notes(missing_parts(results)),
        _summary_section(results),
        _tables_section(results),
        _figures_section(figs),
        _trials_section(results),
        _evaluation_section(results),
        _config_section(results),
    ]
    body = "\n".join(s for s in sections if s)
    title = _e(f"Vantage report: {results.get('name', '(unnamed)')}")
    return (
        f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{title}</title>\n'
        f"<style>{_CSS}</style>\n</head>\n<body>\n{body}\n"
        "<footer>written by vantage.report from results.json</footer>\n</body>\n</html>\n"
    )


def write_report(results: dict[str, Any], run_dir: str | os.PathLike[str]) -> Path:
    """Write ``run_dir/report/report.html`` and its PNGs (each atomically); returns the HTML's path."""
    out_dir = Path(run_dir) / REPORT_DIR
    figs = write_figures(results, out_dir)
    target = out_dir / REPORT_FILE
    with atomic_path(target, suffix=".html") as tmp:
        tmp.write_text(render_html(results, figs), encoding="utf-8")
    return target


# --------------------------------------------------------------------------- markdown


def _md(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _markdown_table(table: Record) -> list[str]:
    columns = list(table.get("columns") or [])
    lines = ["| " + " | ".join(["", *map(_md, columns)]) + " |", "|---|" + "---:|" * len(columns)]
    for label, cells in zip(table.get("rows") or [], table.get("cells") or [], strict=False):
        best = _best_columns(cells)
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
