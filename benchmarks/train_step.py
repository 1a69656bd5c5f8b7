"""A training step's memory format: robomimic's convolutions in NCHW order against channels-last (NHWC).

Robomimic policies (BC's ``cpu`` preset here) now keep their convolution weights channels-last. This
times, side by side in one process on one core, a training step of the same network from the same
seed on the same batches in both formats (the arms alternate over ``--repeats`` passes; the best
pass is shown) and reports the loss after the last step of each, which differs only by the
rounding of the convolution algorithms.

    .venv/bin/python benchmarks/train_step.py [--dataset data/lift200/view_0_0.hdf5] [--steps 10]
"""

from __future__ import annotations

import argparse
import time

import torch

from _report import ROOT, machine, publish
from vantage.policies import get_family
from vantage.policies.base import Precision
from vantage.policies.batches import batch_loader, infinite_batches, spec_of_dataset, training_dataset
from vantage.training import step_precision

FORMATS = {"NCHW": torch.contiguous_format, "channels-last": torch.channels_last}


def fixed_batches(family: str, preset: str, path: str, count: int) -> list:
    """The first ``count`` training batches of ``family``'s ``preset`` on ``path`` (loader seed 0), holding
    the frames a training run's batches hold."""
    fam = get_family(family)
    cfg = fam.config(preset, None)
    data = training_dataset([path], spec_of_dataset(path), frame_stack=cfg.frame_stack, seq_length=cfg.seq_length,
                            future_images=fam.policy_class.future_images)  # fmt: skip
    stream = infinite_batches(batch_loader(data, cfg.batch_size, 0))
    return [next(stream) for _ in range(count)]


def timed_steps(
    family: str,
    preset: str,
    path: str,
    batches: list,
    memory_format: torch.memory_format | None = None,
    precision: Precision = "fp32",
) -> tuple:
    """Seconds per training step (after two warm-up steps) and the last step's loss, from seed 0; the
    steps run as training runs them (``step_precision``), the convolutions in ``memory_format`` if given."""
    fam = get_family(family)
    cfg = fam.config(preset, None)
    torch.manual_seed(0)
    policy = fam.policy_class(cfg, spec_of_dataset(path), "cpu")
    if memory_format is not None:
        policy.algo.nets.to(memory_format=memory_format)

    def step(batch):
        with step_precision(policy.device, precision):
            return policy.train_step(batch)

    for batch in batches[:2]:
        step(batch)
    started = time.perf_counter()
    for batch in batches[2:]:
        loss = step(batch)
    return (time.perf_counter() - started) / (len(batches) - 2), loss


def markdown(result: dict, command: str) -> str:
    rows = [
        f"| {name} | {r['seconds_per_step']:.3f} | {r['samples_per_s']:.0f} | "
        f"{result['arms']['NCHW']['seconds_per_step'] / r['seconds_per_step']:.2f}× | {r['last_loss']:.5f} |"
        for name, r in result["arms"].items()
    ]
    return f"""## Policies: a training step's memory format (BC `{result["preset"]}`)

`{result["dataset"]}`, batch {result["batch_size"]}, {result["steps"]} timed steps after 2 warm-up steps, from seed 0
on the same batches; {result["repeats"]} alternating passes, best shown; one core.

| convolution weights | s / step | samples / s | vs NCHW | loss after the last step |
|---|---:|---:|---:|---:|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/train_step.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/lift200/view_0_0.hdf5")
    parser.add_argument("--family", default="bc")
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = str(ROOT / args.dataset)
    cfg = get_family(args.family).config(args.preset, None)
    batches = fixed_batches(args.family, args.preset, path, args.steps + 2)
    runs: dict[str, list[tuple[float, float]]] = {name: [] for name in FORMATS}
    for _ in range(args.repeats):
        for name, memory_format in FORMATS.items():
            runs[name].append(timed_steps(args.family, args.preset, path, batches, memory_format))
    arms = {}
    for name, values in runs.items():
        seconds, loss = min(values)
        arms[name] = {"seconds_per_step": seconds, "samples_per_s": cfg.batch_size / seconds, "last_loss": loss}
    result = {
        "dataset": args.dataset,
        "family": args.family,
        "preset": args.preset,
        "batch_size": cfg.batch_size,
        "steps": args.steps,
        "repeats": args.repeats,
        "arms": arms,
        "machine": machine(),
    }
    publish("train_step", "train_step.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
