"""Pretrain π0 on D0 (or find it trained already by its key); a continuation goes on from a shorter
run's end instead of step 0 (:mod:`.continuation`)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.policies import get_family
from vantage.policies.base import key_values
from vantage.policies.batches import policy_spec
from vantage.training.checkpoints import (
    Checkpoint,
    datasets_record,
    existing_checkpoint,
    resolve_device,
    run_key,
    write_checkpoint,
)
from vantage.training.loop import StartState, fit, seed_everything
from vantage.training.reliance import reliance_record
from vantage.training.resume import resumable


@dataclass(frozen=True)
class Continuation:
    """Where a π0 run starts instead of step 0: ``start`` builds the state; ``key_part`` is None when
    the result is the very run trained from step 0 (its key unchanged), else what sets it apart;
    ``record`` goes into the checkpoint's metadata."""

    start: StartState
    key_part: str | None
    record: dict[str, Any]


def train(
    family_name: str,
    preset: str,
    datasets: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    device: str = "cpu",
    overrides: dict[str, Any] | None = None,
    threads: int = 1,
    progress: bool = True,
    continuation: Continuation | None = None,
) -> Checkpoint:
    """Train π0 of ``family_name`` with ``preset`` on ``datasets`` (or find it trained already); with
    ``continuation``, go on from a shorter run's end instead of step 0 (:mod:`vantage.training.continuation`)."""
    family = get_family(family_name)
    config = family.config(preset, overrides)
    paths = [Path(p) for p in datasets]
    if not paths:
        raise VantageError("no dataset given: give π0's training data, D0")
    spec = policy_spec(paths[0], config.camera)
    record = datasets_record(paths)
    payload = {
        "family": family.name,
        "config": key_values(config),
        "datasets": record,
        "seed": seed,
        "base": None,
        "spec": spec.as_dict(),  # what the policy reads: a checkpoint made on other inputs is not this one
    }
    if continuation is not None and continuation.key_part:  # not this run from step 0: another key
        payload["continued_from"] = continuation.key_part
    key = run_key(payload)
    if found := existing_checkpoint(Path(out), key):
        return found
    with torch_threads(threads):  # the user's --threads for this run, restored after it
        seed_everything(seed)
        policy = family.policy_class(config, spec, resolve_device(device))
        with resumable(Path(out), key) as resume:
            label = f"train {family.name}"
            start = continuation.start if continuation is not None else None
            fitted, end = fit(
                policy, paths, config.steps, config.epochs, seed, progress, label, resume=resume, start=start
            )
            meta = {
                "family": family.name,
                "preset": preset,
                "config": config.model_dump(mode="json"),
                "spec": spec.as_dict(),
                "seed": seed,
                "datasets": record,
                "base": None,
                "key": key,
                **fitted,
                "reliance": reliance_record(policy, paths[0]),
            }
            if continuation is not None:
                meta["continued_from"] = continuation.record
            checkpoint = write_checkpoint(
                Path(out), policy, meta, with_optimizer=True, curves=resume.curves, end_state=end
            )
        return checkpoint
