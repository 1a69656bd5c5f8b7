"""The quickstart end to end: `make demo` on a fresh clone, its wall time, peak memory and answer.

Clones the repository's committed HEAD into a temporary folder and runs ``make demo`` there (the set-up
included: a new virtual environment from the local package cache, then ``vantage run
configs/quickstart.yaml``), sampling the resident memory of the whole process tree every half second
(peak = the largest sum seen). ``--in-place`` runs only ``vantage run`` in a fresh run folder of this
checkout instead. Targets: ≤ 15 minutes on 2 CPU cores for the fresh clone, ≤ 8 GB, and a plan whose
success over Θ differs from π0's with p < 0.01 on held-out scenes (the paired test the report leads with).

    .venv/bin/python benchmarks/quickstart.py [--in-place] [--keep DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.fileio import write_json
from vantage.pipeline.run_results import RunResults, load_results
from vantage.report.headline import headline

WALL_TARGET_MIN = 15.0
MEMORY_TARGET_GB = 8.0
P_TARGET = 0.01
CONFIG = "configs/quickstart.yaml"


def tree_rss(proc: psutil.Process) -> int:
    """Resident bytes of a process and all its descendants (processes that vanish are skipped)."""
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        with contextlib.suppress(psutil.Error):
            total += p.memory_info().rss
    return total


def watched(command: list[str], cwd: Path) -> tuple[float, int]:
    """Run ``command`` in ``cwd``; (wall seconds, peak process-tree RSS in bytes). Fails with its output's tail."""
    started = time.perf_counter()
    proc = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    tree, peak = psutil.Process(proc.pid), 0
    while proc.poll() is None:
        peak = max(peak, tree_rss(tree))
        time.sleep(0.5)
    output = proc.stdout.read() if proc.stdout else ""
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({proc.returncode}):\n{output[-3000:]}")
    return time.perf_counter() - started, peak


def fresh_clone_demo(where: Path) -> tuple[float, int, Path]:
    """``git clone`` of HEAD, then ``make demo`` in it: (wall seconds of both, peak RSS, its run folder)."""
    clone = where / "vantage"
    started = time.perf_counter()
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    _, peak = watched(["make", "demo"], clone)
    return time.perf_counter() - started, peak, clone / "out" / "quickstart"


def in_place_run(out: Path) -> tuple[float, int, Path]:
    """``vantage run`` of the quickstart config in the fresh run folder ``out`` of this checkout."""
    wall, peak = watched([sys.executable, "-m", "vantage.cli.main", "run", CONFIG, "--out", str(out)], ROOT)
    return wall, peak, out


CELL_FIELDS = ("successes", "trials", "mean", "low", "high")


def _cell(cell) -> dict | None:
    return None if cell is None else {k: getattr(cell, k) for k in CELL_FIELDS}


def _column(name: str, views: list | None, final) -> dict:
    """One column of the record: its views, over Θ / moving camera / default view, and its paired difference
    from π0 over Θ."""
    diff = final.vs_base.views if final is not None and final.vs_base is not None else None
    return {
        "name": name,
        "views": views,
        **{key: _cell(getattr(final, row) if final else None)
           for key, row in (("over_theta", "views"), ("dynamic", "dynamic"), ("default", "default"))},
        "vs_base_over_theta": diff.model_dump() if diff is not None else None,
    }  # fmt: skip


def columns(results: RunResults) -> list[dict]:
    """π0 and each compared column (:func:`_column`)."""
    picks = [(s.name, [list(v) for v in s.best.views] if s.best else None, s.final) for s in results.strategies]
    return [_column("base", [[0.0, 0.0]], results.base.final), *(_column(*pick) for pick in picks)]


def _percent(cell: dict | None) -> str:
    if cell is None:
        return "–"
    low, high = 100 * cell["low"], 100 * cell["high"]
    return f"{cell['successes']}/{cell['trials']} = {100 * cell['mean']:.1f}% [{low:.1f}, {high:.1f}]"


def quickstart_section(record: dict) -> str:
    """The section of docs/benchmarks/tasks.md from the measured record."""
    wall_min = record["wall_s"] / 60
    what = "fresh clone, `make demo` (set-up included)" if record["fresh_clone"] else "`vantage run` in place"
    ok_wall = "meets" if wall_min <= WALL_TARGET_MIN else "misses"
    ok_mem = "meets" if record["peak_rss_gb"] <= MEMORY_TARGET_GB else "misses"
    p = record["headline_p_value"]
    ok_p = "meets" if p is not None and p < P_TARGET else "misses"
    rows = "\n".join(
        f"| {c['name']} | {c['views']} | {_percent(c['over_theta'])} | {_percent(c['dynamic'])} | "
        f"{_percent(c['default'])} | "
        + (
            f"{100 * c['vs_base_over_theta']['mean']:+.1f} [{100 * c['vs_base_over_theta']['low']:+.1f}, "
            f"{100 * c['vs_base_over_theta']['high']:+.1f}], p = {c['vs_base_over_theta']['p_value']:.2g}"
            if c["vs_base_over_theta"]
            else "–"
        )
        + " |"
        for c in record["columns"]
    )
    return f"""## Quickstart end to end (`make demo`)

`{record["command"]}`: {what}, {record["machine"]["cpu_count"]} shared CPU cores, no GPU; the memory of
the whole process tree sampled every half second.{f" Measured while {record['load']}." if record.get("load") else ""}

| wall time | peak memory (process tree RSS) | headline p-value |
|---|---|---|
| {wall_min:.1f} min ({ok_wall} ≤ {WALL_TARGET_MIN:g} min) | {record["peak_rss_gb"]:.2f} GB ({ok_mem} ≤ \
{MEMORY_TARGET_GB:g} GB) | {p:.2g} ({ok_p} < {P_TARGET:g}) |

The report's first sentence: {record["headline"]}

| column | views of its fine-tune | over Θ (held-out scenes) | moving camera | default view | vs π0 over Θ (paired) |
|---|---|---|---|---|---|
{rows}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--in-place", action="store_true", help="only `vantage run`, in this checkout")
    parser.add_argument("--keep", help="folder to keep the clone (or run folder) in (default: a temporary one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(args.keep) if args.keep else Path(tmp)
        if args.in_place:
            wall, peak, out = in_place_run(where / "run")
        else:
            wall, peak, out = fresh_clone_demo(where)
        results = load_results(out)
        if not args.keep:
            shutil.rmtree(where, ignore_errors=True)
    answer = headline(results)
    record = {
        "wall_s": round(wall, 1),
        "peak_rss_gb": round(peak / 1e9, 2),
        "fresh_clone": not args.in_place,
        "config": CONFIG,
        "headline": answer.sentence if answer else None,
        "headline_p_value": answer.difference.p_value if answer else None,
        "columns": columns(results),
        "work": {kind: entry.as_json() for kind, entry in results.work.items()},
        # where the clone was kept is this machine's business, not the command's
        "command": reproduce_command("quickstart.py", parser, argparse.Namespace(**{**vars(args), "keep": None})),
        "machine": machine(),
    }
    write_json(RESULTS / "quickstart.json", record)
    markdown = quickstart_section(record)
    update_section("quickstart", markdown)
    print(markdown)


if __name__ == "__main__":
    main()
