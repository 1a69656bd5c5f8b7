"""Render cost: robosuite's camera observations against Vantage's FastRenderer, side by side.

Both environments replay the same actions from the same seeded scene, so every pair of images
shows the same state; blocks of steps alternate between the two so that a busy shared machine
slows both alike. Reported: ms per frame for rendering alone and for a full control step with
an image, their ratios, and the mean absolute pixel difference (0–255) between the two images.

    .venv/bin/python benchmarks/render.py [--steps 150] [--rounds 3] [--size 84] [--task Lift]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from _report import machine, publish
from vantage.sim.env import ViewpointEnv
from vantage.viewpoints import Viewpoint


def measure(task: str, steps: int, rounds: int, size: int, view: Viewpoint) -> dict:
    envs = {
        "fast": ViewpointEnv(task, seed=0, image_size=size, camera=view, profile="full"),  # robosuite's meshes
        "robosuite": ViewpointEnv(task, seed=0, image_size=size, camera=view, renderer="robosuite"),
    }
    rng = np.random.default_rng(0)
    step_ms: dict[str, list[float]] = {name: [] for name in envs}
    render_ms: dict[str, list[float]] = {name: [] for name in envs}
    diffs: list[float] = []
    for _ in range(rounds):
        actions = rng.uniform(-1, 1, size=(steps, 7))
        images: dict[str, list[np.ndarray]] = {name: [] for name in envs}
        for name, env in envs.items():
            env.reset(seed=0)
            # a full control step: controller, physics and the camera observation
            start = time.perf_counter()
            for action in actions:
                images[name].append(env.step(action)[0][env.image_key])
            step_ms[name].append(1000 * (time.perf_counter() - start) / steps)
            # rendering alone, of the current state
            start = time.perf_counter()
            for _ in range(steps):
                env.render()
            render_ms[name].append(1000 * (time.perf_counter() - start) / steps)
        if not np.array_equal(envs["fast"].get_state(), envs["robosuite"].get_state()):
            raise RuntimeError("the two environments diverged: the image comparison would be meaningless")
        diffs += [
            float(np.abs(a.astype(float) - b.astype(float)).mean())
            for a, b in zip(images["fast"], images["robosuite"], strict=True)
        ]
    for env in envs.values():
        env.close()
    render = {name: statistics.median(v) for name, v in render_ms.items()}
    step = {name: statistics.median(v) for name, v in step_ms.items()}
    return {
        "task": task,
        "view": view.as_list(),
        "image_size": size,
        "steps_per_round": steps,
        "rounds": rounds,
        "ms_per_frame_render": render,
        "ms_per_step_with_image": step,
        "speedup_render": render["robosuite"] / render["fast"],
        "speedup_step": step["robosuite"] / step["fast"],
        "pixel_mad_mean": float(np.mean(diffs)),
        "pixel_mad_max": float(np.max(diffs)),
        "machine": machine(),
    }


def markdown(result: dict, command: str) -> str:
    r, s, m = result["ms_per_frame_render"], result["ms_per_step_with_image"], result["machine"]
    size = result["image_size"]
    return f"""## Rendering: FastRenderer against robosuite camera observations

{result["task"]}, view {tuple(result["view"])}, {size}×{size} images, {result["rounds"]} rounds ×
{result["steps_per_round"]} steps of random actions; the two renderers see the same states; medians over
rounds. CPU only ({m["cpu_count"]} cores, `MUJOCO_GL={m["mujoco_gl"]}`, software llvmpipe).

| path | render only (ms/frame) | control step with image (ms) |
|---|---:|---:|
| robosuite `use_camera_obs=True` | {r["robosuite"]:.1f} | {s["robosuite"]:.1f} |
| Vantage `FastRenderer` | {r["fast"]:.1f} | {s["fast"]:.1f} |
| **ratio (robosuite / Vantage)** | **{result["speedup_render"]:.2f}×** | **{result["speedup_step"]:.2f}×** |

Mean absolute pixel difference between the two images of the same state: {result["pixel_mad_mean"]:.2f}
(max {result["pixel_mad_max"]:.2f}) on the 0–255 scale; what remains is robosuite's multisample
anti-aliasing and reflections, which FastRenderer turns off.

Reproduce: `{command}` (writes `benchmarks/results/render.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="Lift")
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--size", type=int, default=84)
    args = parser.parse_args()
    result = measure(args.task, args.steps, args.rounds, args.size, Viewpoint(0, 0))
    publish("render", "render.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
