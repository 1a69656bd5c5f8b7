"""Demonstrations and re-rendering, measured through the same code paths as `vantage demos` / `vantage render`.

1. Scripted-expert success: `collect_demos` attempts N seeded episodes per task (scene seeds
   0 … N-1 for collection seed 0) and keeps the successful ones.
2. Re-rendering throughput: the Lift demonstrations re-rendered at one view with 1 and with
   2 worker processes (process start-up included), frames per second and their ratio, for each
   render profile in ``--profiles`` (``full`` first: the others' per-core speed-up is against it).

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
from vantage.data.hdf5 import IMAGE_KEY, demo_names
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


def render_throughput(source: Path, folder: Path, profiles: list[str]) -> dict:
    """Frames per second re-rendering ``source`` at one view, per profile with 1 and 2 workers (start-up included)."""
    with h5py.File(source) as f:
        frames = int(sum(f["data"][n]["states"].shape[0] for n in demo_names(f)))
    rates = {}
    for profile in profiles:
        for workers in (1, 2):
            out = folder / f"render_{profile}_{workers}.hdf5"
            start = time.perf_counter()
            render_dataset(source, Viewpoint(30, 15), out, workers=workers, profile=profile, progress=False)
            rates[profile, workers] = frames / (time.perf_counter() - start)
    identical = all(same_images(folder / f"render_{p}_1.hdf5", folder / f"render_{p}_2.hdf5") for p in profiles)
    return {
        "frames": frames,
        "profiles": {
            p: {
                "frames_per_s_1_worker": rates[p, 1],
                "frames_per_s_2_workers": rates[p, 2],
                "workers_ratio": rates[p, 2] / rates[p, 1],
                "per_core_vs_full": rates[p, 1] / rates[profiles[0], 1],
            }
            for p in profiles
        },
        "identical": identical,
    }


def same_images(a: Path, b: Path) -> bool:
    with h5py.File(a) as f, h5py.File(b) as g:
        return all(np.array_equal(f["data"][n][f"obs/{IMAGE_KEY}"][()], g["data"][n][f"obs/{IMAGE_KEY}"][()])
                   for n in demo_names(f))  # fmt: skip


def markdown(result: dict, command: str) -> str:
    rows = "\n".join(
        f"| {r['task']} | {r['kept']}/{r['attempted']} | {100 * r['success_rate']:.0f}% | {r['mean_steps']:.0f} |"
        f" {r['wall_s']:.0f} |"
        for r in result["experts"]
    )
    render = result["render"]
    profile_rows = "\n".join(
        f"| `{name}` | {p['frames_per_s_1_worker']:.0f} | {p['per_core_vs_full']:.2f}× |"
        f" {p['frames_per_s_2_workers']:.0f} | {p['workers_ratio']:.2f}× |"
        for name, p in render["profiles"].items()
    )
    return f"""## Demonstrations: scripted experts and re-rendering

Scripted experts from privileged simulator state, {result["episodes"]} seeded episodes per task
(collection seed 0: scene seeds 0 … {result["episodes"] - 1}), recorded by `collect_demos`, the code of
`vantage demos`; targets Lift ≥ 95%, PickPlaceCan ≥ 90%, NutAssemblySquare ≥ 70%.

| task | kept / attempted | success | mean steps | wall (s, 2 workers) |
|---|---:|---:|---:|---:|
{rows}

Re-rendering the {render["frames"]} Lift frames at view (30, 15), 84×84, through `render_dataset`
(the code of `vantage render`; worker start-up included), per render profile (see "Rendering:
render profiles"), one after another in one run:

| profile | frames/s, 1 worker | vs `full` per core | frames/s, 2 workers | 2 workers vs 1 |
|---|---:|---:|---:|---:|
{profile_rows}

The images of 1 and 2 workers are identical: {render["identical"]}.

Reproduce: `{command}` (writes `benchmarks/results/data.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--tasks", default="Lift,PickPlaceCan,NutAssemblySquare")
    parser.add_argument("--workers", type=int, default=2, help="workers for collecting")
    parser.add_argument("--profiles", default="full,faces50", help="render profiles, `full` first")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        experts = [expert_success(t, args.episodes, folder, args.workers) for t in args.tasks.split(",")]
        lift = next((r["path"] for r in experts if r["task"] == "Lift"), None)
        render = render_throughput(lift, folder, args.profiles.split(",")) if lift else {}
    for r in experts:
        r.pop("path")
    result = {"episodes": args.episodes, "experts": experts, "render": render, "machine": machine()}
    publish("data", "data.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
