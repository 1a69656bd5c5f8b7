"""One control step without images: robosuite's own control substeps against the lean path, per task.

A robosuite control step (20 Hz) is 25 physics substeps, each preceded by the controllers' torque
update. This measures, side by side in one process on one core, the wall time of a control step
with robosuite's controller code (``control="robosuite"``), with the lean path of
``vantage.sim.lean_control`` (``control="lean"``), and of the 25 bare ``mj_step`` calls the same
step makes (the physics floor no controller code can go below), on the same seeded random actions.
The arms alternate over ``--repeats`` passes (best pass shown), and every state of the two control
paths is compared: they must be bit-identical.

    .venv/bin/python benchmarks/control_step.py [--steps 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from _report import machine, publish
from vantage.sim.env import ViewpointEnv
from vantage.sim.tasks import TASKS


def timed_steps(env: ViewpointEnv, actions: np.ndarray, seed: int) -> tuple[float, list[np.ndarray]]:
    """Milliseconds per control step over ``actions`` from scene ``seed``, and the state after each."""
    env.reset(seed=seed)
    states = []
    started = time.perf_counter()
    for action in actions:
        env.step(action)
        states.append(env.get_state())
    return (time.perf_counter() - started) / len(actions) * 1000, states


def bare_physics_ms(env: ViewpointEnv, substeps: int, steps: int) -> float:
    """Milliseconds of ``substeps`` bare ``mj_step`` calls, per control step, from the env's current state."""
    model, data = env.sim.model._model, env.sim.data._data
    started = time.perf_counter()
    for _ in range(steps * substeps):
        mujoco.mj_step(model, data)
    return (time.perf_counter() - started) / steps * 1000


def measure_task(task: str, steps: int, repeats: int) -> dict:
    stock = ViewpointEnv(task, seed=0, images=False, control="robosuite")
    lean = ViewpointEnv(task, seed=0, images=False, control="lean")
    substeps = int(stock.env.control_timestep / stock.env.model_timestep)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, stock.action_dim))
    times: dict[str, list[float]] = {"robosuite": [], "lean": [], "bare": []}
    identical = True
    for seed in range(repeats):
        ms_stock, states_stock = timed_steps(stock, actions, seed)
        ms_lean, states_lean = timed_steps(lean, actions, seed)
        identical &= all(np.array_equal(a, b) for a, b in zip(states_stock, states_lean, strict=True))
        times["robosuite"].append(ms_stock)
        times["lean"].append(ms_lean)
        stock.reset(seed=seed)
        times["bare"].append(bare_physics_ms(stock, substeps, steps))
    stock.close()
    lean.close()
    best = {arm: min(values) for arm, values in times.items()}
    return {
        "task": task,
        "substeps": substeps,
        "ms_per_step": {arm: round(v, 2) for arm, v in best.items()},
        "speedup": round(best["robosuite"] / best["lean"], 2),
        "controller_ms": {arm: round(best[arm] - best["bare"], 2) for arm in ("robosuite", "lean")},
        "states_identical": identical,
        "all_ms": {arm: [round(v, 2) for v in values] for arm, values in times.items()},
    }


def markdown(result: dict, command: str) -> str:
    rows = [
        f"| {r['task']} | {r['ms_per_step']['robosuite']:.2f} | {r['ms_per_step']['lean']:.2f} | "
        f"{r['speedup']:.2f}× | {r['ms_per_step']['bare']:.2f} | {r['controller_ms']['robosuite']:.2f} → "
        f"{r['controller_ms']['lean']:.2f} | {'yes' if r['states_identical'] else '**no**'} |"
        for r in result["tasks"]
    ]
    return f"""## Physics: robosuite's control substeps against the lean path

A control step without images (random actions, {result["steps"]} steps, {result["repeats"]} alternating passes, best
shown; one process on one core): robosuite's own controller code, the lean path
(`vantage.sim.lean_control`, the default), and the bare `mj_step` calls of the same step (25 substeps),
the floor no controller code goes below. "Rest" is a step's time above that floor: controllers, observables
and robosuite's bookkeeping. "Identical": every state of the two control paths bit-identical.

| task | robosuite ms/step | lean ms/step | speed-up | bare `mj_step` × 25 | rest, robosuite → lean | identical |
|---|---:|---:|---:|---:|---:|---|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/control_step.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    result = {
        "steps": args.steps,
        "repeats": args.repeats,
        "tasks": [measure_task(task, args.steps, args.repeats) for task in TASKS],
        "machine": machine(),
    }
    for r in result["tasks"]:
        print(r["task"], r["ms_per_step"], r["speedup"], "identical" if r["states_identical"] else "DIFFERENT")
    publish("control_step", "control_step.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
