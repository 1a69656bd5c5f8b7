"""The results of a run as one JSON-able dict: trials per strategy, final evaluations, the tables.

A table cell is the mean over cameras of each camera's success rate, p̂ = (1/K) Σ_k s_k/n_k, with
its 95% Wilson score interval for n = Σ_k n_k trials (Wilson, 1927; Brown, Cai & DasGupta, 2001).
With equal rollouts per camera, p̂ is the pooled rate, and the pooled binomial variance p(1−p)/n
bounds the variance of the mean over these cameras, Σ_k p_k(1−p_k)/(K² n_k), from above, so the
interval is conservative. Unlike the normal-approximation half-width it does not collapse to zero
at 0% or 100%: 2/2 successes give [34%, 100%], not "100 ± 0".
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vantage.errors import VantageError
from vantage.optim.strategies import known_strategy, table_strategies

FORMAT = "vantage-run"  # the results file's format tag
VERSION = 1  # and its version: a reader refuses newer ones
RESULTS_FILE = "results.json"  # its name in a run folder

TABLE_ROWS = ("default view", "over Θ", "dynamic")


#: The two-sided 95% normal quantile.
Z95 = 1.959963984540054


def wilson_interval(rate: float, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate observed over ``trials``.

    (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n).
    """
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    z2n = z * z / trials
    centre = (rate + z2n / 2) / (1 + z2n)
    half = z * math.sqrt(rate * (1 - rate) / trials + z2n / (4 * trials)) / (1 + z2n)
    low = 0.0 if rate <= 0 else max(0.0, centre - half)  # exact at the edges (no rounding residue)
    high = 1.0 if rate >= 1 else min(1.0, centre + half)
    return low, high


def cell(records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """Mean success over cameras, with its 95% Wilson interval (``low``, ``high``); None without records."""
    if not records:
        return None
    rates = [r["successes"] / r["trials"] for r in records]
    trials = int(sum(r["trials"] for r in records))
    mean = float(sum(rates) / len(rates))
    low, high = wilson_interval(mean, trials)
    return {
        "successes": int(sum(r["successes"] for r in records)),
        "trials": trials,
        "mean": mean,
        "low": low,
        "high": high,
    }


def final_summary(
    default: dict[str, Any], views: Sequence[dict[str, Any]], paths: Sequence[dict[str, Any]]
) -> dict[str, Any]:
    """A FINAL block from per-camera evaluation records (default view, final views, moving paths)."""
    return {
        "default": cell([default]),
        "views": cell(views),
        "dynamic": cell(paths),
        "per_view": [{"view": r["view"], "successes": r["successes"], "trials": r["trials"]} for r in views],
        "per_path": [{"path": r["camera"], "successes": r["successes"], "trials": r["trials"]} for r in paths],
    }


def _final_cells(final: dict[str, Any] | None) -> list[dict[str, Any] | None]:
    if final is None:
        return [None] * len(TABLE_ROWS)
    return [final["default"], final["views"], final["dynamic"]]


def _table(title: str, columns: list[tuple[str, dict[str, Any] | None]]) -> dict[str, Any]:
    cols = [_final_cells(final) for _, final in columns]
    return {
        "title": title,
        "columns": [label for label, _ in columns],
        "rows": list(TABLE_ROWS),
        "cells": [[col[r] for col in cols] for r in range(len(TABLE_ROWS))],
    }


def _column(strategy: dict[str, Any]) -> str:
    """A strategy's Table 1 header: its class's ``column`` when the entry keeps the strategy's name."""
    cls = known_strategy(strategy["strategy"])
    return cls.column_label() if cls is not None and strategy["name"] == cls.name else strategy["name"]


def _columns(table: str, strategies: Sequence[dict[str, Any]], label=lambda s: s["name"]) -> list[tuple[str, Any]]:
    return [(label(s), s["final"]) for kind in table_strategies(table) for s in strategies if s["strategy"] == kind]


def tables(base_final: dict[str, Any] | None, strategies: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Table 1 (base, grid, standard, vantage) and Table 2 (VR entries against vantage), as present.

    Which strategies each table compares, and in what order, is their registered classes' facts.
    """
    t1 = [("base", base_final), *_columns("table1", strategies, _column)]
    t2 = _columns("table2", strategies)
    grouped = any((cls := known_strategy(s["strategy"])) is not None and cls.grouped for s in strategies)
    return {
        "table1": _table("Success rates: base policy, grid, standard (random) and Vantage views", t1)
        if len(t1) > 1
        else None,
        "table2": _table("Viewpoint randomization against Vantage", [("base", base_final), *t2]) if grouped else None,
    }


def trial_record(trials: Sequence[Any], policies: dict[int, str]) -> list[dict[str, Any]]:
    """TRIAL dicts, one per fine-tune: a VR group's suggestions become one trial with several views."""
    groups: dict[int, list[Any]] = {}
    for t in trials:
        groups.setdefault(t.group, []).append(t)
    out = []
    for members in groups.values():
        head = members[0]
        out.append(
            {
                "id": head.id,
                "round": head.round,
                "views": [m.view.as_list() for m in members],
                "state": head.state,
                "successes": head.successes,
                "trials": head.trials,
                "rate": head.success_rate,
                "policy": policies.get(head.group),
            }
        )
    return out


def load_results(run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Read ``run_dir/results.json`` (or the given file) and check it is a vantage-run results file."""
    path = Path(run_dir)
    if path.is_dir() or not path.suffix:
        path = path / RESULTS_FILE
    if not path.is_file():
        raise VantageError(f"no results file {path}: run `vantage run` into this folder first, or give the run folder")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VantageError(f"{path} is not readable JSON ({exc}): rerun `vantage run` to write it again") from None
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt != FORMAT:
        raise VantageError(
            f"{path} is not a vantage-run results file (format {fmt!r}): give the results.json that `vantage run` wrote"
        )
    version = data.get("version")
    if not isinstance(version, int) or version > VERSION:
        raise VantageError(
            f"{path} has results version {version!r}, this vantage reads version {VERSION}: upgrade vantage"
        )
    return data
