"""Stopping a training run the way a crash would, for the resume tests of training and of every family."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vantage.policies import get_family
from vantage.policies.batches import batch_loader, spec_of_dataset
from vantage.training import policy_dataset


class Interrupted(Exception):
    """Raised inside a training step to stop a run the way a crash would."""


def crash_after(monkeypatch, policy_class: type, calls: int) -> None:
    """Make ``policy_class``'s training step raise on its ``calls``-th call from now; the run after
    that one trains normally."""
    real_step, count = policy_class.train_step, {"n": 0}

    def crashing_step(self, batch):
        count["n"] += 1
        if count["n"] == calls:
            monkeypatch.setattr(policy_class, "train_step", real_step)
            raise Interrupted
        return real_step(self, batch)

    monkeypatch.setattr(policy_class, "train_step", crashing_step)


def pass_loader(family_name: str, preset: str, dataset: Path, overrides: dict[str, Any] | None = None):
    """The loader a training run of the family's config draws its passes over ``dataset`` from (seed 0)."""
    family = get_family(family_name)
    policy = family.policy_class(family.config(preset, overrides), spec_of_dataset(dataset))
    return batch_loader(policy_dataset(policy, [dataset]), policy.config.batch_size, seed=0)


def steps_per_pass(family_name: str, preset: str, dataset: Path, overrides: dict[str, Any] | None = None) -> int:
    """Gradient steps in one pass of the family's config over ``dataset``."""
    return len(pass_loader(family_name, preset, dataset, overrides))
