"""A study written out for people and other tools: JSON (summary, snapshots) or CSV (one row per trial)."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vantage.errors import VantageError
from vantage.fileio import atomic_path
from vantage.study.records import Trial
from vantage.viewpoints import CameraRig

CSV_COLUMNS = ("id", "h", "v", "state", "strategy", "round", "group", "successes", "trials", "success_rate")


def trials_csv(trials: Sequence[Trial], rig: CameraRig) -> str:
    """One CSV row per trial of ``trials`` with its view's camera pose on ``rig``."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([*CSV_COLUMNS, "pos_x", "pos_y", "pos_z", "quat_w", "quat_x", "quat_y", "quat_z"])
    for t in trials:
        d = t.as_dict(rig)
        cam = d["camera"]
        row = [t.id, t.view.h, t.view.v, t.state, t.strategy, t.round, t.group, t.successes, t.trials]
        writer.writerow([*row, t.success_rate, *cam["pos"], *cam["quat_wxyz"]])  # type: ignore[index]
    return buf.getvalue()


def write_export(out: str | Path, summary: dict[str, Any], snapshots: list[dict[str, Any]], trials: Sequence[Trial],
                 rig: CameraRig, fmt: str | None = None) -> Path:  # fmt: skip
    """Write ``summary`` and the GP ``snapshots`` as JSON, or ``trials`` as CSV (``fmt`` or the suffix), atomically."""
    out = Path(out)
    fmt = (fmt or out.suffix.lstrip(".")).lower()
    if fmt == "json":
        text = json.dumps({**summary, "snapshots": snapshots}, indent=1) + "\n"
    elif fmt == "csv":
        text = trials_csv(trials, rig)
    else:
        raise VantageError(f"cannot export to {out.name!r}: use a .json or .csv file (or --format json|csv)")
    with atomic_path(out) as tmp:
        tmp.write_text(text)
    return out
