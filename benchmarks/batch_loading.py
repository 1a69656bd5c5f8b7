"""Training throughput of the chunking families with their whole windows' images against the current step's.

robomimic decodes an image for every step of a sample's window; ACT and Diffusion Policy read only the
frames up to the current step (``vantage.policies.windows``). This times, side by side in one process
on one core, the training loop (loading a batch from the dataset file, then one training step) with
robomimic's full windows and with the trimmed ones, from the same seed on the same sample order (the
arms alternate over ``--repeats`` passes; the best pass is shown), and reports the loss after the last
step of each, which must be identical: the trimmed batches hold every frame the loss reads.

    .venv/bin/python benchmarks/batch_loading.py [--dataset data/can200/view_0_0.hdf5] [--families act,diffusion]
"""

from __future__ import annotations

import argparse
import time

import torch

from _report import ROOT, machine, publish
from vantage.policies import get_family
from vantage.policies.base import Precision
from vantage.policies.batches import batch_loader, spec_of_dataset, training_dataset
from vantage.training import step_precision

ARMS = {"whole window": True, "to the current step": False}


def timed_loop(
    family: str, path: str, steps: int, future_images: bool, precision: Precision = "fp32"
) -> dict[str, float]:
    """Seconds per step of loading + training (after two warm-up steps), split, and the last loss; each
    step runs as training runs it (``step_precision``)."""
    fam = get_family(family)
    cfg = fam.config("cpu", None)
    spec = spec_of_dataset(path)
    torch.manual_seed(0)
    policy = fam.policy_class(cfg, spec, "cpu")
    data = training_dataset([path], spec, frame_stack=cfg.frame_stack, seq_length=cfg.seq_length,
                            future_images=future_images)  # fmt: skip
    batches = iter(batch_loader(data, cfg.batch_size, 0))

    def step(batch):
        with step_precision(policy.device, precision):
            return policy.train_step(batch)

    for _ in range(2):
        step(next(batches))
    load = train = 0.0
    for _ in range(steps):
        started = time.perf_counter()
        batch = next(batches)
        loaded = time.perf_counter()
        loss = step(batch)
        load, train = load + loaded - started, train + time.perf_counter() - loaded
    return {"load_s": load / steps, "train_s": train / steps, "step_s": (load + train) / steps, "last_loss": loss}


def markdown(result: dict, command: str) -> str:
    rows = []
    for family, arms in result["families"].items():
        base = arms["whole window"]["step_s"]
        for name, r in arms.items():
            same = "yes" if r["last_loss"] == arms["whole window"]["last_loss"] else "**no**"
            rows.append(
                f"| `{family}` | {name} | {r['load_s']:.3f} | {r['train_s']:.3f} | {r['step_s']:.3f} | "
                f"{base / r['step_s']:.2f}× | {r['last_loss']:.5f} | {same} |"
            )
    return f"""## Policies: a batch's images, whole windows against the current step's (`cpu` presets)

`{result["dataset"]}`, {result["steps"]} timed steps (load a batch, then train on it) after 2 warm-up
steps, from seed 0 on the same sample order; {result["repeats"]} alternating passes, best shown; one
process, one torch thread.

| family | images read | load s / step | train s / step | s / step | speed-up | loss after the last step | same loss |
|---|---|---:|---:|---:|---:|---:|---|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/batch_loading.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/can200/view_0_0.hdf5")
    parser.add_argument("--families", default="act,diffusion")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = str(ROOT / args.dataset)
    runs: dict[str, dict[str, list[dict[str, float]]]] = {}
    for family in args.families.split(","):
        runs[family] = {name: [] for name in ARMS}
        for _ in range(args.repeats):
            for name, future_images in ARMS.items():
                runs[family][name].append(timed_loop(family, path, args.steps, future_images))
    families = {
        f: {name: min(values, key=lambda r: r["step_s"]) for name, values in arms.items()} for f, arms in runs.items()
    }
    result = {"dataset": args.dataset, "steps": args.steps, "repeats": args.repeats, "families": families,
              "machine": machine()}  # fmt: skip
    publish("batch_loading", "batch_loading.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
