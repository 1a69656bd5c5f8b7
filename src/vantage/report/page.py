"""The run report: one self-contained HTML page with its PNG figures, built from ``results.json``.

``write_report`` renders what the results hold and lists what they do not (a run still in progress,
a strategy without a GP, a final evaluation not done yet), so a report can be written at any time.
Every piece of text from the results is HTML-escaped; the page has inline CSS, relative ``<img>``
links to the PNGs beside it, no scripts and no external assets.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from vantage.fileio import atomic_path
from vantage.pipeline.run_results import (
    Difference,
    FinalSummary,
    PathCount,
    ResultTable,
    RunResults,
    StrategyResult,
    TrialResult,
)
from vantage.report.figure_files import HEADLINE_MAP, FigureEntry, write_figures
from vantage.report.headline import headline, repeat_commands
from vantage.report.notes import BASE_LABEL, missing_parts, table_absence
from vantage.report.tables import (
    best_columns,
    finetune_count,
    format_cell,
    format_difference,
    format_duration,
    format_views,
    interval_wording,
    scene_wording,
    seed_caption,
    seed_table,
)

REPORT_DIR = "report"
REPORT_FILE = "report.html"


# --------------------------------------------------------------------------- formatting


class _Html(str):
    """Text that already is HTML, so :func:`_e` leaves it alone."""


def _e(text: object) -> str:
    return text if isinstance(text, _Html) else html.escape(str(text))


def _rate_text(trial: TrialResult) -> str:
    rate = trial.done_rate()
    return "—" if rate is None else f"{100 * rate:.1f}"


def _counts(record: TrialResult | PathCount) -> str:
    s, n = record.successes, record.trials
    return "—" if s is None or n is None else f"{s}/{n}"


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


def _result_table(table: ResultTable) -> str:
    """Table 1 / 2: cells "mean [95% interval]" in percent, the best of each row in bold, counts in the tooltip."""
    rows = []
    for label, cells in zip(table.rows, table.cells, strict=False):
        best = best_columns(cells)
        out: list[object] = [label]
        for j, cell in enumerate(cells):
            text = _e(format_cell(cell))
            tip = f' title="{_e(cell.successes)}/{_e(cell.trials)} successes"' if cell and cell.trials else ""
            out.append(_Html(f"<span{tip}>{f'<strong>{text}</strong>' if j in best else text}</span>"))
        rows.append(out)
    return _table(["", *table.columns], rows, cls="results")


def _tables_section(results: RunResults) -> str:
    parts = [
        "<h2>Tables</h2>",
        f'<p class="hint">Success rate in %, mean over cameras [95% interval: {_e(interval_wording(results))}]; '
        "bold: best of the row.</p>",
    ]
    for key, label in (("table1", "Table 1"), ("table2", "Table 2")):
        table = results.tables.get(key)
        if not table:
            parts.append(f'<h3>{label}</h3><p class="missing">{_e(table_absence(results, key))}</p>')
            continue
        parts.append(f"<h3>{label}: {_e(table.title)}</h3>{_result_table(table)}")
    return "\n".join(parts) + _differences_section(results) + _seeds_section(results)


def _difference_cell(diff: Difference | None) -> object:
    text = _e(format_difference(diff))
    return _Html(f"<strong>{text}</strong>" if diff is not None and diff.excludes_zero() else text)


def _headline_section(results: RunResults, figs: Sequence[FigureEntry]) -> str:
    """The answer first: the best selection against π0 over Θ in one sentence, the success maps of π0 and
    the selections beside each other, and the commands that repeat the study."""
    found = headline(results)
    if found is None:
        return ""
    maps = next((f for f in figs if f.file == HEADLINE_MAP), None)
    picture = f'<img src="{_e(maps.file)}" alt="{_e(maps.heading)}" class="headline-map">' if maps else ""
    commands = "\n".join(repeat_commands(results))
    return (
        f'<section id="headline"><p class="answer">{_e(found.sentence)}</p>{picture}'
        f"<details><summary>Repeat it on your task or rig</summary><pre>{_e(commands)}</pre></details></section>"
    )


def _compared(results: RunResults) -> list[tuple[str, FinalSummary | None]]:
    """Every compared column's final evaluation by name: the strategies' selections, then the camera plans."""
    return [*((s.name, s.final) for s in results.strategies), *((p.name, p.final) for p in results.plans)]


def _differences_section(results: RunResults) -> str:
    """Each selection minus π0, row by row, on the same cameras and scenes, with its paired interval."""
    rows = []
    for name, final in _compared(results):
        vs = final.vs_base if final else None
        if vs is None:
            continue
        cells = [_difference_cell(d) for d in (vs.default, vs.views, vs.dynamic)]
        rows.append([name, *cells])
    if not rows:
        return ""
    header = ["policy − π0", "default (points)", "Θ final views (points)", "dynamic (points)"]
    hint = ('<p class="hint">Paired on the same cameras, rollouts and scenes; [95% interval]; '
            "<b>bold</b>: the interval excludes 0.</p>")  # fmt: skip
    return "\n<h3>Paired differences against π0</h3>\n" + hint + _table(header, rows, cls="differences")


def _seeds_section(results: RunResults) -> str:
    """With ``seeds``: every entry over its seeds, and against the reference entry."""
    if results.seeds is None or not results.seeds.columns:
        return ""
    header, rows = seed_table(results.seeds)
    hint = f'<p class="hint">{_e(seed_caption(results.seeds))}</p>'
    return "\n<h3>Across seeds</h3>\n" + hint + _table(header, rows, cls="seeds")


def _final_cells(final: FinalSummary | None) -> list[str]:
    """The default, Θ and dynamic cells of a final evaluation, formatted ("—" when missing)."""
    final = final or FinalSummary()
    return [format_cell(final.default), format_cell(final.views), format_cell(final.dynamic)]


def _chosen_by(strat: StrategyResult) -> str:
    """The selection rule and its estimate, e.g. "posterior mean (41.2%)"; results before the rule: best observed."""
    if strat.best is None:
        return "—"
    rule = (strat.selection or "best_observed").replace("_", " ")
    return rule if strat.estimate is None else f"{rule} ({100 * strat.estimate:.1f}%)"


def _summary_section(results: RunResults) -> str:
    rows: list[list[object]] = [[BASE_LABEL, "—", "—", "(0, 0)", "—", "—", *_final_cells(results.base.final)]]
    for strat in results.strategies:
        best = strat.best
        rows.append(
            [
                strat.name,
                strat.strategy,
                f"{strat.done_trials()}/{len(strat.trials)}",
                format_views(best.views if best else None),
                _rate_text(best) if best else "—",
                _chosen_by(strat),
                *_final_cells(strat.final),
            ]
        )
    for plan in results.plans:
        made = "1/1" if plan.policy else "0/1"
        rows.append([plan.name, f"camera plan: {_plan_text(plan.cameras)}", made, "a camera per demo", "—", "—",
                     *_final_cells(plan.final)])  # fmt: skip
    header = [
        "policy",
        "strategy",
        "fine-tunes done",
        "best view(s)",
        "best rate (search, %)",
        "chosen by",
        "default (%)",
        "Θ final views (%)",
        "dynamic (%)",
    ]
    return "<h2>Summary</h2>\n" + _table(header, rows, cls="summary")


def _plan_text(cameras: dict) -> str:
    """``stair, 50 demos × 4 views (seed 1)`` for a plan's record."""
    kind, demos, views = cameras.get("kind", "?"), cameras.get("demos", "?"), cameras.get("views_per_demo", 1)
    return f"{kind}, {demos} demos × {views} view{'s' if views != 1 else ''} (seed {cameras.get('seed', '?')})"


def _budget_section(results: RunResults) -> str:
    """What each strategy's search cost: fine-tunes, views recorded (with their demos), CPU minutes."""
    rows = [
        [s.name, finetune_count(s.budget), s.budget.views, _or_dash(s.budget.demos), _or_dash(s.budget.cpu_minutes)]
        for s in results.strategies
        if s.budget is not None
    ]
    rows += [[p.name, 1, "a camera per demo", _or_dash(p.demos), _or_dash(p.cpu_minutes)] for p in results.plans]
    if not rows:
        return ""
    hint = ('<p class="hint">Views recorded: the distinct camera poses whose demonstrations the fine-tunes used '
            "(on a rig, a recording session each). CPU minutes: the fine-tunes made in this run, their "
            "evaluations and their views' renders, from the work log (a job two strategies share counts for "
            "both; a fine-tune answered from a recorded landscape counts none).</p>")  # fmt: skip
    header = ["strategy", "fine-tunes", "views recorded", "demos recorded", "CPU minutes"]
    return "<h3>Budget</h3>\n" + hint + _table(header, rows, cls="budget")


def _or_dash(value: object) -> object:
    return "—" if value is None else value


def _figures_section(figs: Sequence[FigureEntry]) -> str:
    if not figs:
        return '<h2>Figures</h2><p class="missing">No figures: the results hold no trials or evaluations yet.</p>'
    items = [
        f'<figure><h3>{_e(head)}</h3><img src="{_e(name)}" alt="{_e(head)}"><figcaption>{_e(cap)}</figcaption></figure>'
        for name, head, cap in figs
    ]
    return "<h2>Figures</h2>\n" + "\n".join(items)


def _trials_section(results: RunResults) -> str:
    parts = ["<h2>Trials</h2>"]
    for strat in results.strategies:
        trials = strat.trials
        parts.append(f"<h3>{_e(strat.name)} <small>({_e(strat.strategy)})</small></h3>")
        if not trials:
            parts.append('<p class="missing">No trials yet.</p>')
            continue
        best_id = strat.best.id if strat.best else None
        rows = [
            [
                f"{'?' if t.id is None else t.id}{' ★' if best_id is not None and t.id == best_id else ''}",
                "—" if t.round is None else t.round,
                format_views(t.views),
                t.state,
                _counts(t),
                _rate_text(t),
            ]
            for t in trials
        ]
        parts.append(_table(["id", "round", "view(s) (h, v)", "state", "successes/trials", "rate (%)"], rows, "trials"))
    if len(parts) == 1:
        parts.append('<p class="missing">No strategies in the results.</p>')
    return "\n".join(parts)


def _paths_section(results: RunResults) -> str:
    """Per-path success under a moving camera, one column per evaluated policy."""
    finals = [(BASE_LABEL, results.base.final), *_compared(results)]
    finals = [(name, f) for name, f in finals if f and f.per_path]
    if not finals:
        return ""
    paths = list(dict.fromkeys(p.path for _, f in finals for p in f.per_path))
    lookup = {(name, p.path): _counts(p) for name, f in finals for p in f.per_path}
    rows = [[path, *(lookup.get((name, path), "—") for name, _ in finals)] for path in paths]
    return "<h3>Moving camera, per path (successes/trials)</h3>\n" + _table(["path", *(n for n, _ in finals)], rows)


def _evaluation_section(results: RunResults) -> str:
    ev = results.evaluation
    views, final_views = ev.views, ev.final_views
    rollouts = "?" if ev.rollouts is None else ev.rollouts
    final_rollouts = "?" if ev.final_rollouts is None else ev.final_rollouts
    default = ev.final_default_rollouts or ev.final_rollouts
    at_default = f", the default view × {_e(default)}" if default not in (None, ev.final_rollouts) else ""
    items = [
        f"scenes: {_e(scene_wording(ev.scenes))}",
        f"search objective: mean success over {len(views)} views × {_e(rollouts)} rollouts",
        f"final evaluation: {len(final_views)} views × {_e(final_rollouts)} rollouts{at_default}",
        f"moving-camera paths: {_e(', '.join(ev.paths) or 'none')}",
    ]
    lists = "".join(
        f"<details><summary>{_e(label)} ({len(vs)})</summary><p class='views'>{_e(format_views(vs))}</p></details>"
        for label, vs in (("search views", views), ("final views", final_views))
        if vs
    )
    body = "<ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>" + lists
    return "<h2>Evaluation</h2>\n" + body + _paths_section(results)


def _config_section(results: RunResults) -> str:
    config = results.config
    if not config:
        return '<h2>Config</h2><p class="missing">The run config is not recorded.</p>'
    try:
        text = yaml.safe_dump(config, sort_keys=False, allow_unicode=True, default_flow_style=None, width=110)
    except yaml.YAMLError:
        text = json.dumps(config, indent=2, default=str)
    return f"<h2>Config</h2>\n<details><summary>resolved run config</summary><pre>{_e(text)}</pre></details>"


def _header(results: RunResults) -> str:
    meta = [
        ("task", results.task or "?"),
        ("created", results.created or "?"),
        ("wall time", format_duration(results.wall_seconds)),
        ("base policy", results.base.policy or "?"),
    ]
    items = "".join(f"<li><b>{_e(k)}</b> {_e(v)}</li>" for k, v in meta)
    return f"<h1>Vantage run: {_e(_name(results))}</h1>\n<ul class='meta'>{items}</ul>"


def _name(results: RunResults) -> str:
    return "(unnamed)" if results.name is None else results.name


def _notes(notes: Sequence[str]) -> str:
    if not notes:
        return ""
    items = "".join(f"<li>{_e(n)}</li>" for n in notes)
    return f'<section class="notes"><h2>Incomplete or missing in these results</h2><ul>{items}</ul></section>'


_CSS = (Path(__file__).with_name("page.css")).read_text(encoding="utf-8")  # inlined into every page


def render_html(results: RunResults | Mapping[str, Any], figs: Sequence[FigureEntry]) -> str:
    """The report page for ``results`` with the already written figures ``figs``."""
    results = RunResults.of(results)
    sections = [
        _header(results),
        _headline_section(results, figs),
        _summary_section(results),
        _tables_section(results),
        _budget_section(results),
        _figures_section([f for f in figs if f.file != HEADLINE_MAP]),  # shown above
        _trials_section(results),
        _evaluation_section(results),
        _config_section(results),
        _notes(missing_parts(results)),  # what the run does not contain: at the end, after what it does
    ]
    body = "\n".join(s for s in sections if s)
    title = _e(f"Vantage report: {_name(results)}")
    return (
        f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{title}</title>\n'
        f"<style>{_CSS}</style>\n</head>\n<body>\n{body}\n"
        "<footer>written by vantage.report from results.json</footer>\n</body>\n</html>\n"
    )


def write_report(results: RunResults | Mapping[str, Any], run_dir: str | os.PathLike[str]) -> Path:
    """Write ``run_dir/report/report.html`` and its PNGs (each atomically); returns the HTML's path.

    ``results`` is a run's :class:`RunResults`, or a dict shaped as ``results.json`` (validated here).
    """
    results = RunResults.of(results)
    out_dir = Path(run_dir) / REPORT_DIR
    figs = write_figures(results, out_dir)
    target = out_dir / REPORT_FILE
    with atomic_path(target, suffix=".html") as tmp:
        tmp.write_text(render_html(results, figs), encoding="utf-8")
    return target
