"""Policy capability and speed: BC (cpu preset) on scripted Lift demos, and every family's training speed.

1. Capability: 200 scripted Lift demonstrations (collection seed 0) rendered at (0, 0), BC with the
   ``cpu`` preset trained on them (π0), evaluated at (0, 0) over N seeded rollouts.
2. Speed: every family, ``cpu`` preset, trained for a fixed number of gradient steps on the same
   data (one torch thread); samples/s, and the full preset's training time estimated from it.

Artifacts are content-addressed, so a rerun reuses the demos, renders and π0 it finds under
``data/lift200`` and ``runs/lift_bc0``.

    .venv/bin/python experiments/policies/policies.py [--rollouts 50] [--speed-steps 30] [--families bc,...]
    .venv/bin/python experiments/policies/policies.py --device cuda     # the paper presets' speed on a GPU

With ``--device cuda`` only the speed part runs, for every family's ``paper`` preset (its own results
file and section of docs/benchmarks/policies.md); without a visible GPU it says so in one line and exits.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import ROOT, machine, publish
from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.policies import BUILT_IN_FAMILIES, get_family
from vantage.training import train
from vantage.viewpoints import Viewpoint

LIBRARY = {
    "bc": "robomimic 0.3.0 BC",
    "bc_rnn": "robomimic 0.3.0 BC-RNN",
    "bcq": "robomimic 0.3.0 BCQ",
    "bc_transformer": "robomimic 0.3.0 BC-Transformer",
    "diffusion": "Vantage (diffusers schedulers)",
    "act": "Vantage",
}


def lift_demos(folder: Path, episodes: int) -> Path:
    """``episodes`` scripted Lift demonstrations of collection seed 0 (collected if missing)."""
    demos = folder / "demos.hdf5"
    if not demos.exists():
        collect_demos("Lift", episodes, 0, demos, workers=2, progress=False)
    return demos


def lift_default_dataset(folder: Path, episodes: int) -> Path:
    demos = lift_demos(folder, episodes)
    # robosuite's meshes: every result recorded on this dataset was drawn so (the default profile is faces50)
    out = folder / "view_0_0.hdf5"
    return render_dataset(demos, Viewpoint(0, 0), out, profile="full", workers=2, progress=False).path


def capability(dataset: Path, rollouts: int) -> dict:
    start = time.perf_counter()
    checkpoint = train("bc", "cpu", [dataset], ROOT / "runs" / "lift_bc0", seed=0, progress=False)
    train_wall = time.perf_counter() - start
    result = evaluate(
        CheckpointPolicy(str(checkpoint.path)),
        [Viewpoint(0, 0)],
        EvaluationProtocol("Lift", rollouts=rollouts),
        workers=2,
    )
    view = result.cameras[0]
    return {
        "policy": "bc (cpu preset)",
        "train_steps": checkpoint.meta["steps"],
        "train_seconds": checkpoint.meta.get("train_seconds"),
        "train_samples_per_s": checkpoint.meta.get("samples_per_s"),
        "reused_checkpoint": checkpoint.reused,
        "wall_seconds_this_run": round(train_wall, 1),
        "rollouts": view.trials,
        "successes": view.successes,
        "success_rate": view.rate,
        "stderr": result.stderr,
    }


def family_speed(name: str, dataset: Path, steps: int, folder: Path, preset: str = "cpu", device: str = "cpu") -> dict:
    family = get_family(name)
    config = family.config(preset)
    checkpoint = train(
        name, preset, [dataset], folder / name, overrides={"steps": steps}, device=device, progress=False
    )
    meta = checkpoint.meta
    samples_per_epoch = meta["samples"]
    full_steps = config.epochs * max(1, math.ceil(samples_per_epoch / config.batch_size))
    return {
        "family": name,
        "library": LIBRARY[name],
        "batch_size": config.batch_size,
        "steps": steps,
        "samples_per_s": meta["samples_per_s"],
        "cpu_preset_epochs": config.epochs,
        "cpu_preset_minutes_estimated": round(full_steps * config.batch_size / meta["samples_per_s"] / 60, 1),
        "preset": preset,
        "device": device,
    }


def cuda_markdown(result: dict, command: str) -> str:
    rows = "\n".join(
        f"| `{r['family']}` | {r['batch_size']} | {r['samples_per_s']:.0f} | {r['cpu_preset_epochs']} |"
        f" {r['cpu_preset_minutes_estimated'] / 60:.1f} |"
        for r in result["speed"]
    )
    return f"""## Policies: the paper presets on a GPU

Each family's `paper` preset, {result["speed_steps"]} gradient steps on the 200-demo Lift dataset (84×84) on
{result["gpu"]}; the full preset's time is estimated from that speed.

| family | batch | samples/s | paper epochs | est. hours, paper preset |
|---|---:|---:|---:|---:|
{rows}

Reproduce: `{command}` (writes `benchmarks/results/policies_cuda.json`).
"""


def cuda_speed(args: argparse.Namespace, parser: argparse.ArgumentParser, dataset: Path) -> None:
    import torch

    if not torch.cuda.is_available():
        print("no CUDA device is visible here: the paper presets' GPU speed run needs one (skipped)")
        return
    with tempfile.TemporaryDirectory() as tmp:
        speed = [
            family_speed(n, dataset, args.speed_steps, Path(tmp), preset="paper", device="cuda")
            for n in args.families.split(",")
        ]
    result = {"speed": speed, "speed_steps": args.speed_steps, "gpu": torch.cuda.get_device_name(0),
              "machine": machine()}  # fmt: skip
    publish("policies_cuda", "policies.py", result, cuda_markdown, parser, args)


def markdown(result: dict, command: str) -> str:
    cap = result["capability"]
    rows = "\n".join(
        f"| `{r['family']}` | {r['library']} | {r['batch_size']} | {r['samples_per_s']:.0f} |"
        f" {r['cpu_preset_epochs']} | {r['cpu_preset_minutes_estimated']:.0f} |"
        for r in result["speed"]
    )
    trained = (
        f"{cap['train_steps']} steps in {cap['train_seconds'] / 60:.1f} min, {cap['train_samples_per_s']:.0f} samples/s"
        if cap.get("train_seconds")
        else f"{cap['train_steps']} steps"
    )
    return f"""## Policies: capability and training speed

**Capability** — BC, `cpu` preset, trained on {cap["demos"]} scripted Lift demonstrations rendered at (0, 0)
({trained}), evaluated at (0, 0) over {cap["rollouts"]} seeded rollouts (evaluation seeds, never a
demonstration's scene): **{cap["successes"]}/{cap["rollouts"]} = {100 * cap["success_rate"]:.0f}% success**
(binomial s.e. {100 * cap["stderr"]:.0f} points). Target: ≥ 80%.

**Training speed** — each family, `cpu` preset, {result["speed_steps"]} gradient steps on the same data
(84×84 images, one torch thread, 2 shared cores); the full preset's time is estimated from that speed
for the {cap["demos"]}-demo Lift dataset.

| family | implementation | batch | samples/s | cpu-preset epochs | est. minutes, cpu preset |
|---|---|---:|---:|---:|---:|
{rows}

A sample is one training window: one frame for `bc` and `bcq` (BCQ also runs its critic and VAE), a
10-step sequence for `bc_rnn`, a 4-frame context for `bc_transformer`, 2 frames + 16 actions for
`diffusion`, a 20-action chunk for `act`.

Reproduce: `{command}` (writes `benchmarks/results/policies.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=50)
    parser.add_argument("--demos", type=int, default=200, help="scripted Lift demonstrations (collection seed 0)")
    parser.add_argument("--speed-steps", type=int, default=30)
    parser.add_argument("--families", default=",".join(BUILT_IN_FAMILIES))
    parser.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    args = parser.parse_args()
    dataset = lift_default_dataset(ROOT / "data" / f"lift{args.demos}", args.demos)
    if args.device == "cuda":
        cuda_speed(args, parser, dataset)
        return
    cap = capability(dataset, args.rollouts)
    with tempfile.TemporaryDirectory() as tmp:
        speed = [family_speed(n, dataset, args.speed_steps, Path(tmp)) for n in args.families.split(",")]
    cap["demos"] = args.demos
    result = {"capability": cap, "speed": speed, "speed_steps": args.speed_steps, "machine": machine()}
    publish("policies", "policies.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
