"""A policy family from outside Vantage: a small MLP from the low-dim observations to the action.

Registered through the entry-point group ``vantage.policies`` (see ``pyproject.toml``); it uses only
what ``vantage.policies.base`` offers, as a lab's own policy would.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from pydantic import Field

from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig


class ToyMLPConfig(PolicyConfig):
    hidden: int = Field(32, ge=1, description="width of the hidden layer")


class ToyMLP(Policy):
    family = "toy_mlp"
    config_class = ToyMLPConfig

    def __init__(self, config: ToyMLPConfig, spec: ObsSpec, device: str = "cpu") -> None:
        super().__init__(config, spec, device)
        width = sum(size for _, size in spec.low_dim)
        self.net = torch.nn.Sequential(
            torch.nn.Linear(width, config.hidden),
            torch.nn.Tanh(),
            torch.nn.Linear(config.hidden, spec.action_dim),
            torch.nn.Tanh(),
        ).to(self.device)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=config.learning_rate)

    def _inputs(self, obs: dict[str, Any]) -> torch.Tensor:
        parts = [torch.as_tensor(np.asarray(obs[k]) if not torch.is_tensor(obs[k]) else obs[k]) for k in
                 self.spec.low_dim_keys]  # fmt: skip
        n = parts[0].shape[0]
        return torch.cat([p.reshape(n, -1).float() for p in parts], dim=1).to(self.device)

    def _loss(self, batch: dict[str, Any]) -> torch.Tensor:
        target = batch["actions"][:, 0].float().to(self.device)
        return torch.nn.functional.mse_loss(self.net(self._inputs(batch["obs"])), target)

    def train_step(self, batch: dict[str, Any]) -> float:
        self.net.train()
        loss = self._loss(batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return float(loss.detach())

    @torch.no_grad()
    def loss(self, batch: dict[str, Any]) -> float:
        self.net.eval()
        return float(self._loss(batch))

    def new_episode(self) -> None:
        return None  # no per-episode state

    @torch.no_grad()
    def act_episodes(self, obs: dict[str, np.ndarray], episodes: list[Any]) -> np.ndarray:
        self.net.eval()
        return self.net(self._inputs(obs)).cpu().numpy().astype(np.float64)

    def optimizers(self) -> list[torch.optim.Optimizer]:
        return [self.optimizer]

    def state_dict(self) -> dict[str, Any]:
        return {"net": self.net.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["net"])


FAMILY = Family(
    name="toy_mlp",
    policy_class=ToyMLP,
    presets={
        "tiny": {"batch_size": 8, "learning_rate": 1e-3, "hidden": 16},
        "cpu": {"batch_size": 32, "learning_rate": 1e-3, "epochs": 5},
        "paper": {"batch_size": 32, "learning_rate": 1e-4, "epochs": 50, "hidden": 256},
    },
    finetune_presets={"cpu": {"epochs": 2, "warmup_steps": 10}},
)
