"""Render profiles: frame time and pixel difference against robosuite's own images, side by side.

The benchmark states are the first ``--demos`` scripted Lift demonstrations of the capability
dataset, every ``--stride``-th step, seen from four views. For each profile (``full`` and the
simplified ones of :mod:`vantage.sim.meshes`) the fast renderer draws every state; its images are
compared with robosuite's own camera observation of the same state (the renderer robomimic datasets
are made with) and with the ``full`` profile's. Frame time is the best of ``--repeats`` alternating
passes over the states, one core, 84 × 84; ratios are against ``full`` in the same run.

    .venv/bin/python benchmarks/render_profiles.py [--demos 3] [--stride 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import h5py
import numpy as np

from _report import ROOT, machine, publish
from vantage.sim.env import ViewpointEnv
from vantage.sim.meshes import RENDER_PROFILES, triangles, visual_meshes
from vantage.sim.render import FastRenderer
from vantage.viewpoints import Viewpoint

VIEWS = [Viewpoint(0, 0), Viewpoint(30, 15), Viewpoint(-45, -30), Viewpoint(60, 45)]
DATA = ROOT / "data" / "lift200" / "demos.hdf5"
#: the largest mean difference (grey levels, 0–255) a default profile may have against robosuite's images
MAX_MEAN_DIFFERENCE = 3.0


def benchmark_states(demos: int, stride: int) -> list[np.ndarray]:
    with h5py.File(DATA) as f:
        names = sorted(f["data"], key=lambda n: int(n.split("_")[1]))[:demos]
        return [state for n in names for state in f[f"data/{n}/states"][::stride]]


def robosuite_images(states: list[np.ndarray], view: Viewpoint) -> list[np.ndarray]:
    with ViewpointEnv("Lift", seed=0, camera=view, renderer="robosuite") as env:
        return [env.reset_to(state)[env.image_key] for state in states]


def profile_pass(env: ViewpointEnv, renderer: FastRenderer, states: list[np.ndarray]) -> tuple[list, float]:
    """Every state drawn by ``renderer``: the images and the mean milliseconds per frame (draw + read)."""
    import mujoco

    model, data = env.sim.model._model, env.sim.data._data
    images, seconds = [], 0.0
    for state in states:
        env.set_state(state)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        start = time.perf_counter()
        images.append(renderer.render(data))
        seconds += time.perf_counter() - start
    return images, 1000 * seconds / len(states)


def mean_difference(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    return float(np.mean([np.abs(x.astype(np.int16) - y.astype(np.int16)).mean() for x, y in zip(a, b, strict=True)]))


def measure(demos: int, stride: int, repeats: int) -> dict:
    states = benchmark_states(demos, stride)
    rows: dict[str, dict] = {name: {"ms": [], "vs_robosuite": [], "vs_full": []} for name in RENDER_PROFILES}
    with ViewpointEnv("Lift", seed=0, images=False) as env:
        model = env.sim.model._model
        meshes = visual_meshes(model)
        for view in VIEWS:
            reference = robosuite_images(states, view)
            env.set_camera(view)
            renderers = {name: FastRenderer(model, env.task.camera, 84, 84, profile=name) for name in RENDER_PROFILES}
            images: dict[str, list] = {}
            times: dict[str, list[float]] = {name: [] for name in RENDER_PROFILES}
            for _ in range(repeats):
                for name, renderer in renderers.items():
                    images[name], ms = profile_pass(env, renderer, states)
                    times[name].append(ms)
            for name in RENDER_PROFILES:
                rows[name]["ms"].append(min(times[name]))
                rows[name]["vs_robosuite"].append(mean_difference(images[name], reference))
                rows[name]["vs_full"].append(mean_difference(images[name], images["full"]))
            for renderer in renderers.values():
                renderer.close()
        from vantage.sim.meshes import render_model

        faces = {name: triangles(render_model(model, name), meshes) for name in RENDER_PROFILES}
    full_ms = float(np.mean(rows["full"]["ms"]))
    result = {}
    for name, row in rows.items():
        ms = float(np.mean(row["ms"]))
        result[name] = {
            "reduction": RENDER_PROFILES[name],
            "visual_mesh_faces": faces[name],
            "frame_ms": ms,
            "speed_vs_full": full_ms / ms,
            "mean_difference_vs_robosuite": float(np.mean(row["vs_robosuite"])),
            "max_view_difference_vs_robosuite": float(np.max(row["vs_robosuite"])),
            "mean_difference_vs_full": float(np.mean(row["vs_full"])),
        }
    return {"states": len(states), "views": [v.as_list() for v in VIEWS], "profiles": result}


def fastest_within_bound(profiles: dict[str, dict]) -> str:
    """The fastest profile whose mean difference from robosuite's images stays within the bound."""
    allowed = [n for n, p in profiles.items() if p["mean_difference_vs_robosuite"] <= MAX_MEAN_DIFFERENCE]
    return min(allowed, key=lambda n: profiles[n]["frame_ms"])


def markdown(result: dict, command: str) -> str:
    rows = [
        f"| `{name}` | {p['reduction']:.2f} | {p['visual_mesh_faces']:,} | {p['frame_ms']:.2f} |"
        f" {p['speed_vs_full']:.2f}× | {p['mean_difference_vs_robosuite']:.2f} |"
        f" {p['max_view_difference_vs_robosuite']:.2f} | {p['mean_difference_vs_full']:.2f} |"
        for name, p in result["profiles"].items()
    ]
    return f"""## Rendering: render profiles (simplified visual meshes)

{result["states"]} states of the first Lift demonstrations × {len(result["views"])} views, 84 × 84, one core
(llvmpipe); frame time = draw + read-back, best of the alternating passes. Differences are mean
absolute differences in grey levels (0–255) per pixel and channel, against robosuite's own camera
observation of the same state (which also has multisampling and reflections, which the fast
renderer turns off) and against the `full` profile.

| profile | faces removed | mesh faces | ms / frame | vs `full` | diff. vs robosuite | worst view | diff. vs `full` |
|---|---:|---:|---:|---:|---:|---:|---:|
{chr(10).join(rows)}

Fastest profile within {MAX_MEAN_DIFFERENCE:g} grey levels of robosuite's images: `{result["fastest_within_bound"]}`.

Reproduce: `{command}` (writes `benchmarks/results/render_profiles.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=3)
    parser.add_argument("--stride", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    result = measure(args.demos, args.stride, args.repeats)
    result["fastest_within_bound"] = fastest_within_bound(result["profiles"])
    result["machine"] = machine()
    publish("render_profiles", "render_profiles.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
