"""What acts in an evaluation: a picklable recipe (a checkpoint folder, the task's scripted expert) that
each worker process builds its policy from once."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from vantage.errors import VantageError
from vantage.sim.meshes import ROBOSUITE_PROFILE

if TYPE_CHECKING:
    from vantage.sim.env import Actor


class PolicySource(Protocol):
    """Picklable recipe for a policy, built once inside each worker."""

    def build(self, env: Any) -> Actor: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class CheckpointPolicy:
    """A trained checkpoint folder (``vantage train`` / ``vantage finetune``); ``acting``: (key, value)
    pairs of the family's settings of how it acts (e.g. ACT's ``temporal_ensemble``), weights unchanged."""

    path: str
    device: str = "cpu"
    acting: tuple[tuple[str, Any], ...] = ()

    @property
    def render_profile(self) -> str:
        """The render profile of the images the policy was trained on: evaluation draws the same way."""
        from vantage.training import read_checkpoint

        return str(read_checkpoint(self.path).meta["spec"].get("render_profile", ROBOSUITE_PROFILE))

    def build(self, env: Any) -> Actor:
        from vantage.training import load_policy

        policy, _ = load_policy(self.path, self.device, dict(self.acting))
        if policy.spec.image_size != env.image_size:
            raise VantageError(
                f"{self.path}: trained on {policy.spec.image_size}px images, evaluated at {env.image_size}px: "
                f"use --size {policy.spec.image_size}"
            )
        if policy.spec.render_profile != env.profile:
            raise VantageError(
                f"{self.path}: trained on images of render profile {policy.spec.render_profile!r}, "
                f"evaluated with {env.profile!r}: evaluate with the policy's own profile"
            )
        return policy

    def describe(self) -> str:
        return self.path + "".join(f" {key}={value}" for key, value in self.acting)


@dataclass(frozen=True)
class ExpertPolicy:
    """The task's scripted expert (privileged state): a reference whose success is known."""

    task: str

    def build(self, env: Any) -> Actor:
        from vantage.sim.experts import make_expert

        return make_expert(self.task, env)

    def describe(self) -> str:
        return f"expert:{self.task}"


class RewrittenObservations:
    """A built policy that acts on its observations as ``rewrite`` changes them: what a diagnostic evaluation
    shows a policy in place of the truth (its camera input held at one pose, its image frozen to one frame),
    while the environment, the scenes and the rest of the observation stay as they are."""

    def __init__(self, policy: Any, rewrite: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]]) -> None:
        self.policy, self.rewrite, self.spec = policy, rewrite, policy.spec

    def reset(self, slots: int) -> None:
        self.policy.reset(slots)

    def reset_slot(self, slot: int) -> None:
        self.policy.reset_slot(slot)

    def act_batch(self, obs: dict[str, np.ndarray], slots: Any) -> np.ndarray:
        return self.policy.act_batch(self.rewrite(obs), slots)
