"""Fine-tune from π0 on D0 ∪ Dθ with the family's fine-tune settings, and check that π0's view survives.

A fine-tune always restarts from π0's exact weights (the paper's protocol: it keeps the BO
objective stationary); fine-tuning from a fine-tune is refused. How it trains (learning rate,
warm-up, schedule, length, D0's share of each batch, whether Adam's moments carry over) is a
:class:`~vantage.policies.base.FinetuneSettings`: the preset's measured choice, with overrides.

The forgetting check: before and after training, the policy's loss (eval mode, fixed batches) on
D0's held-out demos (``mask/valid``; its training demos when it has none). Measured on Lift with BC
(docs/benchmarks/fine-tuning.md, the probe), the two fine-tunes that lost success at (0, 0) by 3 and 9 of 30
rollouts ended 12% and 7% above π0's held-out loss, the ones that kept it 10% or more below; the
loss on D0's training demos fell for all of them (the fine-tune trains on them too), so it cannot
tell them apart. The check does not see every loss: a fine-tune at (−51.4, 0) fell to 24/30 at
(0, 0) with its held-out loss 21% below π0's.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vantage.data.hdf5 import open_dataset, read_mask
from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.policies import get_family
from vantage.policies.base import FinetuneSettings, Policy, key_values
from vantage.policies.batches import batch_loader
from vantage.safe_files import load_state
from vantage.training.camera_start import camera_aware_start
from vantage.training.checkpoints import (
    OPTIMIZER,
    WEIGHTS,
    Checkpoint,
    datasets_record,
    existing_checkpoint,
    load_policy,
    resolve_device,
    run_key,
    weights_digest,
    write_checkpoint,
)
from vantage.training.loop import fit, policy_dataset, seed_everything
from vantage.training.reliance import reliance_record
from vantage.training.resume import resumable

# a fine-tune whose held-out D0 loss ends above this multiple of π0's is reported as forgetting
# (measured: forgetting fine-tunes 1.07 and 1.12, the others 0.90 or lower)
FORGETTING_RATIO = 1.05
# the D0 loss is the mean over at most this many fixed batches (seeded, the same for π0 and the fine-tune)
D0_LOSS_BATCHES = 32


def learning_rate_schedule(settings: FinetuneSettings, peak: float) -> Callable[[int, int], float]:
    """``rate(step, total)``: linear warm-up to ``peak`` over ``warmup_steps``, then constant or cosine to 0."""
    warmup = settings.warmup_steps

    def rate(step: int, total: int) -> float:
        if warmup and step < warmup:
            return peak * (step + 1) / warmup
        if settings.schedule == "constant":
            return peak
        span = max(1, total - warmup)
        return peak * 0.5 * (1.0 + math.cos(math.pi * min(1.0, (step - warmup) / span)))

    return rate


def held_out_split(d0: Path) -> str:
    """``valid`` when D0 has held-out demos, else ``train``."""
    with open_dataset(d0) as f:
        return "valid" if read_mask(f, "valid") else "train"


def d0_batches(policy: Policy, d0: Path, split: str, batches: int = D0_LOSS_BATCHES, seed: int = 0) -> list:
    """At most ``batches`` seeded batches of D0's ``split`` demos, read once and kept, so that π0 and
    the fine-tune are scored on the very same samples."""
    loader = batch_loader(policy_dataset(policy, [d0], split), policy.config.batch_size, seed)
    return [batch for _, batch in zip(range(batches), loader, strict=False)]


def mean_loss(policy: Policy, batches: list) -> float:
    """Mean eval-mode loss of ``policy`` over ``batches``."""
    return float(np.mean([policy.loss(batch) for batch in batches]))


def d0_loss(policy: Policy, d0: Path, split: str) -> float:
    """Mean eval-mode loss of ``policy`` over the fixed batches of D0's ``split`` demos."""
    return mean_loss(policy, d0_batches(policy, d0, split))


def _load_base_optimizer_state(policy: Policy, base: Path) -> None:
    path = base / OPTIMIZER
    if not path.is_file():
        raise VantageError(
            f"{base}: π0 has no {OPTIMIZER} (trained before optimizer state was saved): "
            "set the fine-tune's optimizer_state to fresh, or retrain π0"
        )
    states = load_state(path, policy.device)
    optimizers = policy.optimizers()
    if len(states) != len(optimizers):
        raise VantageError(f"{path}: {len(states)} optimizer states for {len(optimizers)} optimizers: retrain π0")
    for optimizer, state in zip(optimizers, states, strict=True):
        optimizer.load_state_dict(state)


def finetune(
    base: str | os.PathLike[str],
    datasets: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
    device: str = "cpu",
    threads: int = 1,
    progress: bool = True,
) -> Checkpoint:
    """Fine-tune from π0's exact weights on ``datasets`` (D0 first, then Dθ …) with the preset's settings.

    ``overrides`` replace fields of the family's :class:`FinetuneSettings` for this preset. The
    result's metadata holds the settings and the forgetting check (``d0_loss``: the split used, π0's
    and the fine-tune's loss on it, their ratio, and ``forgetting``: whether it passed ``FORGETTING_RATIO``).
    """
    policy, base_ckpt = load_policy(base, resolve_device(device))
    meta0 = base_ckpt.meta
    if meta0.get("base") is not None:
        raise VantageError(
            f"{base}: this is a fine-tune of {meta0['base']['path']}: fine-tune from π0 itself, "
            "never from an earlier fine-tune"
        )
    paths = [Path(p) for p in datasets]
    if not paths:
        raise VantageError("no dataset given: give D0, then each Dθ")
    settings = get_family(meta0["family"]).finetune_settings(meta0.get("preset", ""), overrides)
    record = datasets_record(paths)
    key = run_key({"base": base_ckpt.key, "datasets": record, "seed": seed, "settings": key_values(settings)})
    if found := existing_checkpoint(Path(out), key):
        return found
    with torch_threads(threads):  # the user's --threads for this run, restored after it
        seed_everything(seed)
        start = weights_digest(policy)
        if start != meta0.get("weights_sha256", start):
            raise VantageError(f"{base}: {WEIGHTS} changed since it was trained: retrain π0")
        if settings.camera != "none":
            if settings.optimizer_state == "base":
                raise VantageError("a camera-aware fine-tune widens π0's first layer: its optimizer_state is fresh")
            policy = camera_aware_start(policy, settings.camera, paths[0])
        if settings.optimizer_state == "base":
            _load_base_optimizer_state(policy, base_ckpt.path)
        peak = settings.learning_rate or policy.config.learning_rate
        split = held_out_split(paths[0])
        check_batches = d0_batches(policy, paths[0], split)
        before = mean_loss(policy, check_batches)
        with resumable(Path(out), key) as resume:
            fitted, _ = fit(
                policy,
                paths,
                settings.steps,
                settings.epochs,
                seed,
                progress,
                f"finetune {meta0['family']}",
                learning_rate=learning_rate_schedule(settings, peak),
                base_fraction=settings.base_fraction,
                precision=settings.precision,
                resume=resume,
            )
            after = mean_loss(policy, check_batches)
            # a camera-aware fine-tune of a blind π0 reads other inputs than π0: its own config and spec
            widened = (
                {"config": policy.config.model_dump(mode="json"), "spec": policy.spec.as_dict()}
                if settings.camera != "none"
                else {}
            )
            ratio = after / before if before > 0 else math.inf
            meta = {
                **{k: meta0[k] for k in ("family", "preset", "config", "spec")},
                **widened,
                "seed": seed,
                "datasets": record,
                "base": {"path": str(base_ckpt.path), "key": base_ckpt.key},
                "finetune": settings.model_dump(mode="json"),
                "learning_rate": peak,
                "initial_weights_sha256": start,
                "key": key,
                "d0_loss": {
                    "split": split,
                    "base": before,
                    "finetune": after,
                    "ratio": ratio,
                    "forgetting": bool(ratio > FORGETTING_RATIO),
                },
                **fitted,
                "reliance": reliance_record(policy, paths[0]),
            }
            checkpoint = write_checkpoint(Path(out), policy, meta, curves=resume.curves)
        return checkpoint


def forgetting_warning(checkpoint: Checkpoint) -> str | None:
    """One line when a fine-tune's loss on D0 ended markedly above π0's; None otherwise (or unmeasured)."""
    check = checkpoint.meta.get("d0_loss")
    if not check or not check.get("forgetting"):
        return None
    return (
        f"warning: {checkpoint.path}: loss on D0 ({check['split']} demos) rose from π0's {check['base']:.4f} "
        f"to {check['finetune']:.4f} "
        f"({check['ratio']:.2f}×): the fine-tune is forgetting the default view; lower the fine-tune's "
        "learning_rate or add warmup_steps"
    )
