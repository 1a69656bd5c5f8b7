"""The quickstart end to end: wall time and peak memory of ``vantage run configs/quickstart.yaml``.

Runs the command in a fresh run folder as a subprocess (what ``make demo`` does) and samples the
resident memory of its whole process tree (the run, its worker processes and their children)
every half second; peak = the largest sum seen. Targets: ≤ 15 minutes on 2 CPU cores, ≤ 8 GB.
Afterwards (not timed) π0 and every fine-tune are evaluated at the default view with
``--default-rollouts`` rollouts each, the same scenes for all: does a fine-tune keep what π0 knew?

    .venv/bin/python benchmarks/quickstart.py [--config configs/quickstart.yaml] [--keep DIR] [--default-rollouts 20]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.evaluation import CheckpointPolicy, evaluate
from vantage.fileio import write_json
from vantage.pipeline.results import wilson_interval
from vantage.pipeline.run_results import load_results
from vantage.viewpoints import DEFAULT_VIEW

WALL_TARGET_MIN = 15.0
MEMORY_TARGET_GB = 8.0


def tree_rss(proc: psutil.Process) -> int:
    """Resident bytes of a process and all its descendants (processes that vanish are skipped)."""
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        with contextlib.suppress(psutil.Error):
            total += p.memory_info().rss
    return total


def measure(config: Path, out: Path) -> dict[str, object]:
    command = [sys.executable, "-m", "vantage.cli.main", "run", str(config), "--out", str(out)]
    started = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    watched = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, tree_rss(watched))
        time.sleep(0.5)
    wall = time.perf_counter() - started
    output = proc.stdout.read() if proc.stdout else ""
    if proc.returncode != 0:
        raise SystemExit(f"vantage run failed ({proc.returncode}):\n{output[-3000:]}")
    results = load_results(out)
    return {"wall_s": round(wall, 1), "peak_rss_gb": round(peak / 1e9, 2), "results": results}


def default_view_success(policies: list[Path], rollouts: int) -> list[dict[str, int]]:
    """Successes at (0, 0) of each policy over ``rollouts`` seeded rollouts (scene seed 0 for all)."""
    out = []
    for policy in policies:
        result = evaluate(CheckpointPolicy(str(policy)), "Lift", [DEFAULT_VIEW], rollouts=rollouts, workers=2,
                          progress=False)  # fmt: skip
        out.append({"successes": result.cameras[0].successes, "trials": result.cameras[0].trials})
    return out


def _count(c: dict[str, int]) -> str:
    low, high = wilson_interval(c["successes"] / c["trials"], c["trials"])
    return f"{c['successes']}/{c['trials']} [{100 * low:.0f}, {100 * high:.0f}]"


def quickstart_section(record: dict, default_rollouts: int) -> str:
    """BENCHMARKS.md's section from the measured record (``--section-only`` rewrites it from the file)."""
    work = ", ".join(f"{k} {v['count']}× {v['seconds'] / 60:.1f} min" for k, v in record["work"].items())
    wall_min = record["wall_s"] / 60
    ok_wall = "meets" if wall_min <= WALL_TARGET_MIN else "misses"
    ok_mem = "meets" if record["peak_rss_gb"] <= MEMORY_TARGET_GB else "misses"
    selected = f"{record['selected_over_views'] or 0:.1%} at {record['selected_view']}"
    cells = [
        f"{wall_min:.1f} min ({ok_wall} ≤ {WALL_TARGET_MIN:g} min)",
        f"{record['peak_rss_gb']:.2f} GB ({ok_mem} ≤ {MEMORY_TARGET_GB:g} GB)",
        str(record["fine_tunes"]),
        f"{record['base_over_views']:.1%}",
        selected,
    ]
    at_default = record["default_view"]
    return f"""## Quickstart end to end (`make demo`)

`{record["command"]}` runs `vantage run {record["config"]}` in a fresh folder
({record["machine"]["cpu_count"]} shared CPU cores, no GPU) and samples the memory of its whole process tree.

| wall time | peak memory (process tree RSS) | fine-tunes | π0 over the final views | selected policy, same views |
|---|---|---|---|---|
| {" | ".join(cells)} |

Work done (summed over worker processes, which run side by side): {work}.

At the default view ({default_rollouts} rollouts each, scene seed 0, 95% Wilson interval), π0:
{_count(at_default["base"])}; its fine-tunes: {", ".join(_count(c) for c in at_default["fine_tunes"])}.
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/quickstart.yaml")
    parser.add_argument("--keep", help="run folder to keep (default: a temporary one)")
    parser.add_argument("--default-rollouts", type=int, default=20, help="π0 and each fine-tune at (0, 0)")
    parser.add_argument("--section-only", action="store_true", help="rewrite BENCHMARKS.md from the last record")
    args = parser.parse_args()
    if args.section_only:
        record = json.loads((RESULTS / "quickstart.json").read_text())
        update_section("quickstart", quickstart_section(record, args.default_rollouts))
        return
    config = ROOT / args.config
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep) if args.keep else Path(tmp) / "run"
        m = measure(config, out)
        results = m.pop("results")
        strategy = results.strategies[0]
        tuned = [out / t.policy for t in strategy.trials if t.policy]
        at_default = default_view_success([out / results.base.policy, *tuned], args.default_rollouts)
    base, best = results.base.final, strategy.final
    record = {
        **m,
        "config": args.config,
        "work": {kind: entry.as_json() for kind, entry in results.work.items()},
        "fine_tunes": len(strategy.trials),
        "base_over_views": base.views.mean,
        "selected_over_views": best.views.mean if best else None,
        "selected_view": [list(v) for v in strategy.best.views] if strategy.best else None,
        "default_view": {"base": at_default[0], "fine_tunes": at_default[1:]},
        "command": reproduce_command("quickstart.py", parser, args),
        "machine": machine(),
    }
    write_json(RESULTS / "quickstart.json", record)
    markdown = quickstart_section(record, args.default_rollouts)
    update_section("quickstart", markdown)
    print(markdown)


if __name__ == "__main__":
    main()
