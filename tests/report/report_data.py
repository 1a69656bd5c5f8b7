"""A synthetic ``vantage run`` results dict with known numbers, for the report tests (and sample reports)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from vantage.pipeline.results import wilson_interval

View = tuple[float, float]
SMALL_VIEWS: list[View] = [(0, 0), (30, 15), (-45, 0), (60, -30), (-90, 45), (90, 45), (0, -45), (-60, -15)]


def cell(successes: int, trials: int) -> dict[str, Any]:
    """A CELL as ``vantage run`` writes it: the rate with its 95% Wilson interval."""
    mean = successes / trials
    low, high = wilson_interval(mean, trials)
    return {"successes": successes, "trials": trials, "mean": mean, "low": low, "high": high}


def trial(
    tid: int, rnd: int, views: Sequence[View], successes: int | None, trials: int = 20, state: str | None = None
) -> dict[str, Any]:
    """A TRIAL: done with ``successes`` out of ``trials``; pending (or ``state``) when successes is None."""
    done = successes is not None
    return {
        "id": tid,
        "round": rnd,
        "views": [list(v) for v in views],
        "state": "done" if done else state or "pending",
        "successes": successes,
        "trials": trials if done else None,
        "rate": successes / trials if done else None,
        "policy": f"runs/x/ft_{tid}.pt" if done else None,
    }


def final(
    views: Sequence[View], success: Callable[[float, float], float], trials: int = 10, dynamic: bool = True
) -> dict[str, Any]:
    """A FINAL whose per-view successes are round(success(h, v) * trials)."""
    per_view = [{"view": list(v), "successes": round(success(*v) * trials), "trials": trials} for v in views]
    s = sum(p["successes"] for p in per_view)
    n = sum(p["trials"] for p in per_view)
    per_path = [{"path": f"path{i}", "successes": i, "trials": 5} for i in range(3)]
    return {
        "default": cell(round(success(0, 0) * trials), trials),
        "views": cell(s, n),
        "dynamic": cell(sum(p["successes"] for p in per_path), 15) if dynamic else None,
        "per_view": per_view,
        "per_path": per_path if dynamic else [],
    }


def with_difference(mine: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    """``mine`` (a FINAL) with its paired difference over Θ from ``base``'s, as ``vantage run`` writes it
    (a normal-approximation interval here: the numbers are made up, their shape is not)."""
    a, b = mine["views"], base["views"]
    mean = a["mean"] - b["mean"]
    stderr = math.sqrt(a["mean"] * (1 - a["mean"]) / a["trials"] + b["mean"] * (1 - b["mean"]) / b["trials"])
    p = math.erfc(abs(mean) / stderr / math.sqrt(2)) if stderr else 0.0
    views = {"mean": mean, "low": mean - 1.96 * stderr, "high": mean + 1.96 * stderr, "stderr": stderr,
             "clusters": a["trials"], "method": "paired t over rollouts", "p_value": p}  # fmt: skip
    return {**mine, "vs_base": {"views": views}}


def base_success(h: float, v: float) -> float:
    """π0: good only near the default view."""
    return max(0.0, 1.0 - math.hypot(h / 50, v / 30))


def tuned_success(h: float, v: float) -> float:
    """After fine-tuning: broad, weaker overhead and at the far sides."""
    return min(1.0, max(0.0, 0.9 - 0.35 * (abs(h) / 90) ** 2 - 0.3 * max(0.0, -v - 15) / 30))


def snapshot(rnd: int, n_obs: int, n_h: int = 19, n_v: int = 10) -> dict[str, Any]:
    """A SNAP on an n_h × n_v grid (v-major), sharpening with the round."""
    gh = [-90 + 180 * i / (n_h - 1) for i in range(n_h)]
    gv = [-45 + 90 * j / (n_v - 1) for j in range(n_v)]
    mean = [tuned_success(h, v) * (0.5 + 0.5 * rnd / 4) for v in gv for h in gh]
    std = [0.3 / rnd * (0.5 + abs(h) / 180 + abs(v) / 90) for v in gv for h in gh]
    return {
        "round": rnd,
        "n_obs": n_obs,
        "acq_value": 0.8 / rnd,
        "hyperparameters": {"lengthscale": [0.3, 0.4], "lengthscale_deg": [54.0, 36.0], "outputscale": 0.1},
        "grid_h": gh,
        "grid_v": gv,
        "mean": mean,
        "std": std,
    }


def make_results(final_views: Sequence[View] = SMALL_VIEWS, name: str = "lift-bc-demo") -> dict[str, Any]:
    """Grid (no GP), vantage (with snapshots), vr2 (multi-view trials, no final) and a pending trial."""
    grid_trials = [
        trial(1, 1, [(0, 0)], 10),
        trial(2, 1, [(45, 15)], 12),
        trial(3, 2, [(-45, 15)], 8),
        trial(4, 2, [(0, -30)], 6),
    ]
    vantage_trials = [
        trial(1, 1, [(30, 15)], 9),
        trial(2, 1, [(-60, 0)], 5),
        trial(3, 2, [(15, 30)], 14),
        trial(4, 2, [(45, 30)], 11),
        trial(5, 3, [(20, 25)], 16),
        trial(6, 3, [(0, 40)], None, state="failed"),
        trial(7, 4, [(25, 20)], None),
    ]
    vr_trials = [
        trial(1, 1, [(10, 10), (-70, -20)], 7),
        trial(2, 1, [(80, 40), (-20, -40)], 4),
        trial(3, 2, [(50, 0), (-30, 30)], 9),
    ]
    base = final(final_views, base_success)
    strategies = [
        {
            "name": "grid",
            "strategy": "grid",
            "trials": grid_trials,
            "best": grid_trials[1],
            "final": with_difference(final(final_views, lambda h, v: 0.7 * tuned_success(h, v)), base),
            "snapshots": [],
        },
        {
            "name": "vantage",
            "strategy": "vantage",
            "trials": vantage_trials,
            "best": vantage_trials[4],
            "final": with_difference(final(final_views, tuned_success), base),
            "snapshots": [snapshot(2, 2), snapshot(3, 4), snapshot(4, 5)],
        },
        {"name": "vr2", "strategy": "vr", "trials": vr_trials, "best": vr_trials[2], "final": None, "snapshots": []},
    ]
    table1 = {
        "title": "Lift, BC: success by camera setting",
        "columns": ["Base", "Grid", "Vantage"],
        "rows": ["Default", "Θ", "Dynamic"],
        "cells": [
            [cell(10, 10), cell(10, 10), cell(10, 10)],
            [{"successes": 29, "trials": 50, "mean": 0.58, "ci95": 0.137}, cell(31, 50), cell(40, 50)],
            [cell(3, 15), cell(5, 15), None],
        ],
    }
    table2 = {
        "title": "Augmentation strategies",
        "columns": ["VR (2 views)", "Vantage (1 view)"],
        "rows": ["Lift (BC)"],
        "cells": [[None, cell(40, 50)]],
    }
    return {
        "format": "vantage-run",
        "version": 1,
        "name": name,
        "task": "Lift",
        "created": "2025-01-02T03:04:05+00:00",
        "wall_seconds": 3725.0,
        "config": {"task": "Lift", "policy": {"family": "bc"}, "budget": 8, "strategies": ["grid", "vantage", "vr2"]},
        "evaluation": {
            "views": [[0, 0], [30, 15], [-30, 15]],
            "rollouts": 20,
            "final_views": [list(v) for v in final_views],
            "final_rollouts": 10,
            "paths": ["path0", "path1", "path2"],
            "seed": 0,
            "final_seed": 1,
            "scenes": "per_view",
        },
        "base": {"label": "base", "policy": "runs/x/base.pt", "final": base},
        "strategies": strategies,
        "tables": {"table1": table1, "table2": table2},
    }
