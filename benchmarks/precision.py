"""Training arithmetic: a training step in fp32 against bf16 mixed precision, per family (``cpu`` presets).

Times, side by side in one process on one core, training steps of the same network from the same seed
on the same batches in fp32 and in bf16 (``vantage.training.step_precision``, the context every π0 and
fine-tune step runs in), the arms alternating over ``--repeats`` passes (the best pass is shown), and
reports the loss after the last step of each. bf16 pays off where the CPU multiplies bfloat16 natively
(AMX or AVX-512 BF16; ``lscpu`` lists ``amx_bf16`` / ``avx512_bf16``); elsewhere it is emulated and slower.
Whether bf16 learns as well is measured by training π0 with it (the ``capability`` experiment's ``bc_bf16``
variant: ``python experiments/run.py capability --variant bc_bf16``).

    .venv/bin/python benchmarks/precision.py [--families bc,act,diffusion] [--steps 10] [--repeats 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from _report import ROOT, machine, publish
from batch_loading import timed_loop
from train_step import fixed_batches, timed_steps
from vantage.policies import get_family

PRECISIONS = ("fp32", "bf16")


def cpu_flags() -> list[str]:
    """The CPU's bfloat16 features as Linux lists them."""
    text = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    return sorted(f for f in flags if "bf16" in f)


def markdown(result: dict, command: str) -> str:
    rows = []
    for family, arms in result["families"].items():
        base = arms["fp32"]["seconds_per_step"]
        for name, r in arms.items():
            loaded = r["seconds_per_step_with_loading"]
            rows.append(
                f"| `{family}` | {name} | {r['seconds_per_step']:.3f} | {r['samples_per_s']:.0f} | "
                f"{base / r['seconds_per_step']:.2f}× | {loaded:.3f} | "
                f"{arms['fp32']['seconds_per_step_with_loading'] / loaded:.2f}× | {r['last_loss']:.5f} |"
            )
    flags = ", ".join(result["cpu_bf16_flags"]) or "none"
    return f"""## Policies: a training step in fp32 against bf16 mixed precision (`cpu` presets)

`{result["dataset"]}`, each family's `cpu` batch, {result["steps"]} timed steps after 2 warm-up steps, from
seed 0 on the same batches; {result["repeats"]} alternating passes, best shown; one torch thread. CPU bfloat16
features: {flags}. "With loading": the same, each batch drawn from the loader inside the timing (decoding,
crops, collation; `batch_loading.py`'s loop), as a training run spends it.

| family | precision | s / step | samples / s | vs fp32 | s / step with loading | vs fp32 | loss after the last step |
|---|---|---:|---:|---:|---:|---:|---:|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/precision.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/lift200/view_0_0.hdf5")
    parser.add_argument("--families", default="bc,act,diffusion")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = str(ROOT / args.dataset)
    families = {}
    for family in args.families.split(","):
        fam = get_family(family)
        batch_size = fam.config("cpu", None).batch_size
        batches = fixed_batches(family, "cpu", path, args.steps + 2)
        runs: dict[str, list[tuple[float, float]]] = {name: [] for name in PRECISIONS}
        loaded: dict[str, list[float]] = {name: [] for name in PRECISIONS}
        for _ in range(args.repeats):
            for name in PRECISIONS:
                runs[name].append(timed_steps(family, "cpu", path, batches, precision=name))
                loop = timed_loop(family, path, args.steps, fam.policy_class.future_images, precision=name)
                loaded[name].append(loop["step_s"])
        families[family] = {
            name: {"seconds_per_step": s, "samples_per_s": batch_size / s, "last_loss": loss,
                   "seconds_per_step_with_loading": min(loaded[name])}
            for name, (s, loss) in ((name, min(values)) for name, values in runs.items())
        }  # fmt: skip
    result = {
        "dataset": args.dataset,
        "steps": args.steps,
        "repeats": args.repeats,
        "families": families,
        "cpu_bf16_flags": cpu_flags(),
        "machine": machine(),
    }
    publish("precision", "precision.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
