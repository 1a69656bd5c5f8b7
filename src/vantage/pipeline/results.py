"""The results of a run as one JSON-able dict: trials per strategy, final evaluations, the tables.

A table cell is the mean over cameras of each camera's success rate with the half-width of its
95% interval, 1.96·√(Σ_k p_k(1−p_k)/n_k)/K (binomial per camera, cameras independent) — the
same estimate ``vantage evaluate`` prints.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

FORMAT = "vantage-run"
VERSION = 1

#: Table 1's columns (the paper's): base π0, then these strategies in this order, under their labels.
TABLE1_STRATEGIES = ("grid", "random", "vantage")
TABLE_ROWS = ("default view", "over Θ", "dynamic")


def cell(records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """Mean success over cameras, with its 95% half-width; None without records."""
    if not records:
        return None
    rates = [r["successes"] / r["trials"] for r in records]
    variance = sum(p * (1 - p) / r["trials"] for p, r in zip(rates, records, strict=True))
    return {
        "successes": int(sum(r["successes"] for r in records)),
        "trials": int(sum(r["trials"] for r in records)),
        "mean": float(sum(rates) / len(rates)),
        "ci95": float(1.96 * math.sqrt(variance) / len(records)),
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
    """The paper calls random views "standard"."""
    return "standard" if strategy["name"] == "random" else strategy["name"]


def tables(base_final: dict[str, Any] | None, strategies: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Table 1 (base, grid, standard, vantage) and Table 2 (VR entries against vantage), as present."""
    t1 = [("base", base_final)]
    t1 += [(_column(s), s["final"]) for kind in TABLE1_STRATEGIES for s in strategies if s["strategy"] == kind]
    vr = [(s["name"], s["final"]) for s in strategies if s["strategy"] == "vr"]
    vantage = [(s["name"], s["final"]) for s in strategies if s["strategy"] == "vantage"]
    return {
        "table1": _table("Success rates: base policy, grid, standard (random) and Vantage views", t1)
        if len(t1) > 1
        else None,
        "table2": _table("Viewpoint randomization against Vantage", [("base", base_final), *vr, *vantage])
        if vr
        else None,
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
