"""Demonstrations and re-rendering, measured through the same code paths as `vantage demos` / `vantage render`.

1. Scripted-expert success: `collect_demos` attempts N seeded episodes per task (scene seeds
   0 … N-1 for collection seed 0) and keeps the successful ones.
2. Re-rendering throughput: the Lift demonstrations re-rendered at one view with 1 and with
   2 worker processes (process start-up included), frames per second and their ratio.

    .venv/bin/python benchmarks/data.py [--episodes 50] [--tasks Lift,PickPlaceCan,NutAssemblySquare]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from _report import machine, publish
from vantage.data.collect import collect_demos
from vantage.data.hdf5 import demo_names
from vantage.data.render import render_dataset
from vantage.viewpoints import Viewpoint


def expert_success(task: str, episodes: int, folder: Path, workers: int) -> dict:
    start = time.perf_counter()
    path, attempted, kept = collect_demos(task, episodes, 0, folder / f"{task}.hdf5", workers=workers, progress=False)
    seconds = time.perf_counter() - start
    with h5py.File(path) as f:
        lengths = [f["data"][n]["actions"].shape[0] for n in demo_names(f)]
    return {
        "task": task,
        "attempted": attempted,
        "kept": kept,
        "success_rate": kept / attempted,
        "mean_steps": float(np.mean(lengths)) if lengths else None,
        "wall_s": round(seconds, 1),
        "workers": workers,
        "path": path,
    }


def render_throughput(source: Path, folder: Path) -> dict:
    with h5py.File(source) as f:
        frames = int(sum(f["data"][n]["states"].shape[0] for n in demo_names(f)))
    rates = {}
    for workers in (1, 2):
        start = time.perf_counter()
        render_dataset(source, Viewpoint(30, 15), folder / f"render_{workers}.hdf5", workers=workers, progress=False)
        rates[workers] = frames / (time.perf_counter() - start)
    with h5py.File(folder / "render_1.hdf5") as a, h5py.File(folder / "render_2.hdf5") as b:
        identical = all(
            np.array_equal(a["data"][n]["obs/agentview_image"][()], b["data"][n]["obs/agentview_image"][()])
            for n in demo_names(a)
        )
    return {
        "frames": frames,
        "frames_per_s_1_worker": rates[1],
        "frames_per_s_2_workers": rates[2],
        "ratio": rates[2] / rates[1],
        "identical": identical,
    }


def markdown(result: dict, command: str) -> str:
    rows = "\n".join(
        f"| {r['task']} | {r['kept']}/{r['attempted']} | {100 * r['success_rate']:.0f}% | {r['mean_steps']:.0f} |"
        f" {r['wall_s']:.0f} |"
        for r in result["experts"]
    )
    render = result["render"]
    return f"""## Demonstrations: scripted experts and re-rendering

Scripted experts from privileged simulator state, {result["episodes"]} seeded episodes per task
(collection seed 0: scene seeds 0 … {result["episodes"] - 1}), recorded by `collect_demos`, the code of
`vantage demos`; targets Lift ≥ 95%, PickPlaceCan ≥ 90%, NutAssemblySquare ≥ 70%.

| task | kept / attempted | success | mean steps | wall (s, 2 workers) |
|---|---:|---:|---:|---:|
{rows}

Re-rendering the {render["frames"]} Lift frames at view (30, 15), 84×84, through `render_dataset`
(the code of `vantage render`; worker start-up included): **{render["frames_per_s_1_worker"]:.0f} frames/s
with 1 worker, {render["frames_per_s_2_workers"]:.0f} frames/s with 2 workers** (ratio
{render["ratio"]:.2f}×, on 2 shared cores); the two files' images are identical: {render["identical"]}.

Reproduce: `{command}` (writes `benchmarks/results/data.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--tasks", default="Lift,PickPlaceCan,NutAssemblySquare")
    parser.add_argument("--workers", type=int, default=2, help="workers for collecting")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        experts = [expert_success(t, args.episodes, folder, args.workers) for t in args.tasks.split(",")]
        lift = next((r["path"] for r in experts if r["task"] == "Lift"), None)
        render = render_throughput(lift, folder) if lift else {}
    for r in experts:
        r.pop("path")
    result = {"episodes": args.episodes, "experts": experts, "render": render, "machine": machine()}
    publish("data", "data.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
