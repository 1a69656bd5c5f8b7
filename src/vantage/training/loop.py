"""The one training loop every run shares (π0, fine-tunes, continuations): seeded, batched over the
datasets' union (optionally weighted towards D0), mixed precision where asked, resumable after a stop."""

from __future__ import annotations

import math
import random
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import ConcatDataset, DataLoader
from tqdm import tqdm

from vantage.errors import VantageError
from vantage.policies.base import Policy, Precision
from vantage.policies.batches import batch_loader, training_dataset
from vantage.training.curves import CurveWriter
from vantage.training.resume import (
    ResumePoint,
    restore_training,
    saved_streams,
    set_random_streams,
    skip_batches,
    training_state,
)

#: ``start(policy, loader)``: the state a run goes on from, as :func:`training_state` makes it
StartState = Callable[[Policy, DataLoader], dict[str, Any]]


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def policy_dataset(policy: Policy, datasets: Sequence[Path], split: str = "train"):
    """The union of ``datasets``' ``split`` demos, windowed as ``policy`` trains on them."""
    cfg = policy.config
    return training_dataset(
        datasets,
        policy.spec,
        frame_stack=cfg.frame_stack,
        seq_length=cfg.seq_length,
        split=split,
        dataset_keys=getattr(policy, "dataset_keys", ("actions",)),
        future_images=policy.future_images,
    )


def steps_in_all(steps: int | None, epochs: int, samples: int, batch_size: int) -> int:
    """Gradient steps of a run: ``steps`` when given, else ``epochs`` passes of ``samples`` in batches."""
    return steps if steps is not None else epochs * max(1, math.ceil(samples / batch_size))


def sampling_weights(sizes: Sequence[int], base_fraction: float) -> torch.Tensor:
    """Per-sample weights over concatenated parts: the first part gets ``base_fraction`` of the mass,
    the others share the rest by size."""
    rest = sum(sizes[1:])
    first = torch.full((sizes[0],), base_fraction / sizes[0], dtype=torch.float64)
    others = torch.full((rest,), (1.0 - base_fraction) / rest, dtype=torch.float64)
    return torch.cat([first, others])


def set_learning_rate(optimizers: Sequence[torch.optim.Optimizer], rate: float) -> None:
    for optimizer in optimizers:
        for group in optimizer.param_groups:
            group["lr"] = rate


def step_precision(device: torch.device, precision: Precision) -> torch.autocast:
    """The context a training step runs in: bf16 is torch's automatic mixed precision (matrix products
    and convolutions in bfloat16, reductions, losses, weights and optimizer state in float32); fp32 is
    a no-op. Entered per step: autocast caches its bfloat16 copies of the weights until it exits, and
    they go stale at the optimizer's step. No loss scaling is needed, as bfloat16 has float32's range."""
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16")


def fit(
    policy: Policy,
    datasets: Sequence[Path],
    steps: int | None,
    epochs: int,
    seed: int,
    progress: bool,
    label: str,
    *,
    learning_rate: Callable[[int, int], float] | None = None,
    base_fraction: float | None = None,
    precision: Precision | None = None,
    resume: ResumePoint,
    start: StartState | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Train ``policy`` on the union of ``datasets`` for ``steps`` (or ``epochs``) gradient steps;
    returns what the run did (steps, losses, time) and its state after the last step.

    ``learning_rate(step, total)``, when given, is written into every optimizer before each step
    (a fine-tune's schedule; π0 trains at its config's rate). ``base_fraction`` draws that share
    of every batch from the first dataset (D0) instead of sampling the union uniformly. Each step runs in
    ``precision`` (default: the policy config's; :func:`step_precision`). The training
    curves go into ``resume``'s folder (:class:`CurveWriter`), the state is saved there at most every
    ``RESUME_EVERY_S`` seconds, and a run stopped earlier goes on from its last saved step. A run with
    nothing saved of its own starts from ``start(policy, loader)`` when given (a shorter run's end,
    :mod:`vantage.training.continuation`) instead of step 0.
    """
    cfg = policy.config
    data = policy_dataset(policy, datasets)
    total = steps_in_all(steps, epochs, len(data), cfg.batch_size)
    weights = None
    if base_fraction is not None and isinstance(data, ConcatDataset):
        weights = sampling_weights([len(part) for part in data.datasets], base_fraction)
    loader = batch_loader(data, cfg.batch_size, seed, cfg.num_workers, weights=weights)
    optimizers = policy.optimizers()
    step, losses, earlier_seconds, into_pass = 0, [], 0.0, 0
    saved, origin = resume.load(), "saved by a run that stopped"
    if saved is None and start is not None:
        saved, origin = start(policy, loader), "the end of the shorter run it goes on from"
        if saved["step"] >= total:
            raise VantageError(
                f"the run to go on from trained {saved['step']} steps already and this one trains {total}: "
                "ask for more epochs or steps"
            )
    if saved is not None:
        step, losses, earlier_seconds, into_pass = restore_training(policy, loader, saved)
        if progress:
            print(f"{label}: going on from step {step} of {total}, {origin}", file=sys.stderr)
    started = time.perf_counter()
    bar = tqdm(total=total, initial=step, desc=label, unit="step", disable=not progress)
    curves = CurveWriter(resume.curves, cfg.batch_size, first_step=step)
    pass_start = loader.generator.get_state()
    while step < total:
        pass_start = loader.generator.get_state()  # with into_pass, enough to draw this pass again
        batches = iter(loader)
        if into_pass:  # a run saved part-way through this pass: draw its order again, skip what it trained on
            skip_batches(batches, into_pass)
            set_random_streams(saved_streams(saved))
        for batch in batches:
            if learning_rate is not None:
                set_learning_rate(optimizers, learning_rate(step, total))
            with step_precision(policy.device, precision or cfg.precision):
                losses.append(policy.train_step(batch))
            bar.update(1)
            if len(losses) % 10 == 0:
                bar.set_postfix(loss=f"{np.mean(losses[-10:]):.4f}")
            curves.add(step, losses[-1], policy.loss_terms, optimizers[0].param_groups[0]["lr"])
            step, into_pass = step + 1, into_pass + 1
            if step == total:
                break
            if resume.due():
                curves.flush()
                seconds = earlier_seconds + time.perf_counter() - started
                resume.save(training_state(policy, pass_start, into_pass, step, losses, seconds))
        if step < total:  # the pass ran out; at the last step, where it stopped is the end state's
            into_pass = 0
    bar.close()
    curves.close()
    seconds = earlier_seconds + time.perf_counter() - started
    fitted = {
        "steps": total,
        "samples": len(data),
        "first_loss": losses[0],
        "final_loss": float(np.mean(losses[-10:])),
        "train_seconds": round(seconds, 2),
        "samples_per_s": round(total * cfg.batch_size / seconds, 2),
    }
    if saved is not None:
        fitted["resumed_at_step"] = int(saved["step"])
    return fitted, training_state(policy, pass_start, into_pass, step, losses, seconds)
