"""Diffusion Policy (Chi et al., RSS 2023): denoise an action sequence conditioned on observations.

Training (DDPM, Ho et al., 2020): for actions ``a⁰`` (the ``seq_length`` = T_p actions from the
current step), noise ``ε ~ N(0, I)`` and a step ``k ~ U{0..K-1}``,
``aᵏ = √ᾱ_k a⁰ + √(1-ᾱ_k) ε`` and the loss is ``‖ε - ε_θ(aᵏ, k, c)‖²`` where ``c`` are the
features of the last ``frame_stack`` = T_o observations. ``ε_θ`` is a 1-D temporal U-Net whose
residual blocks are FiLM-conditioned (Perez et al., 2018) on ``[emb(k), c]``:
``h ← γ(c) ⊙ h + β(c)`` per channel.

Inference: ``n_inference_steps`` reverse steps from Gaussian noise, ancestral DDPM (``sampler:
ddpm``, the paper's simulation setting; fewer steps than training skip timesteps evenly) or
deterministic DDIM (``ddim``, Song et al., 2021, η = 0); the first ``action_horizon`` = T_a actions
are executed, then the policy re-plans (receding horizon). Acting and :meth:`loss` use EMA weights.
The sampler matters on a CPU-sized model: on 10 Lift demos (1,500 steps, 84 px) the same weights
succeed from 6 of the 10 demos' own initial states with 10 DDPM steps and 0 of 10 with 10 DDIM steps;
DDIM's samples were twice as far from the demos' actions (open loop, gripper 0.48 against 0.28 mean
absolute error), and 100 DDIM steps were worse still.

Actions are scaled per dimension from their training range to [-1, 1] before noising and back
after sampling (Chi et al., §IV-C). Without it the model learns robosuite's raw OSC deltas at one
absolute error for every dimension, though on scripted Lift demos three of them span only 6–21% of
[-1, 1]; measured on 10 Lift demos after 1,500 steps, the mean open-loop error of those three fell
from 0.12–0.16 to 0.01–0.02 with the scaling (their spread: 0.01–0.06).

The ``paper`` preset follows the paper's CNN variant (Chi et al., Table 11 / their code): T_o = 2,
T_p = 16, T_a = 8; ResNet-18 with GroupNorm and spatial softmax; U-Net (256, 512, 1024), kernel 5;
100 DDPM training steps with the squared-cosine schedule, ε-prediction, samples clipped to [-1, 1];
AdamW lr 1e-4, betas (0.95, 0.999), weight decay 1e-6, 500 warm-up steps; EMA with power 0.75 up to
0.9999; 100 DDPM steps at inference. Departure: the learning rate stays constant after the warm-up
(the paper decays it by a cosine). The ``cpu`` preset shrinks the networks for one CPU core (small conv, U-Net
(64, 128), EMA 0.999, 50 warm-up steps, lr 3e-4) and samples 10 DDPM steps.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from pydantic import Field, model_validator
from torch import nn

from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig
from vantage.policies.encoders import (
    EMA,
    ActionNormalization,
    ActionNormalizer,
    EncoderName,
    ImageEncoder,
    ObsEncoder,
    PoolName,
    batch_to_device,
)


def _schedulers() -> tuple[type, type]:
    """diffusers' DDPM and DDIM schedulers (imported on first use: diffusers is heavy).

    diffusers imports ``torch._dynamo``, which loads Triton; Vantage loads Triton before any GL
    context it makes (:func:`vantage.sim.render.load_triton_before_gl`), since Triton's LLVM
    loaded after Mesa's llvmpipe crashes the process.
    """
    from diffusers import DDIMScheduler, DDPMScheduler

    return DDPMScheduler, DDIMScheduler


class DiffusionConfig(PolicyConfig):
    """Diffusion Policy settings; defaults are the paper's CNN-based variant."""

    frame_stack: int = Field(2, ge=1, description="observation horizon T_o")
    seq_length: int = Field(16, ge=1, description="prediction horizon T_p")
    action_horizon: int = Field(8, ge=1, description="actions executed before re-planning, T_a ≤ T_p")
    encoder: EncoderName = "resnet18_gn"
    pool: PoolName = "spatial_softmax"
    image_feature_dim: int = Field(64, ge=1)
    conv_channels: int = Field(32, ge=1, description="width of the small_conv encoder")
    crop_fraction: float = Field(0.9, gt=0, le=1, description="random-crop side / image side (1 = no crop)")
    down_dims: tuple[int, ...] = (256, 512, 1024)
    kernel_size: int = Field(5, ge=1)
    n_groups: int = Field(8, ge=1, description="GroupNorm groups in the U-Net")
    diffusion_step_embed_dim: int = Field(256, ge=2)
    n_diffusion_steps_train: int = Field(100, ge=1)
    n_inference_steps: int = Field(10, ge=1, description="denoising steps at inference")
    sampler: Literal["ddpm", "ddim"] = Field("ddpm", description="ancestral DDPM, or deterministic DDIM (η = 0)")
    beta_schedule: str = "squaredcos_cap_v2"
    ema_decay: float = Field(0.9999, ge=0, lt=1)
    weight_decay: float = Field(1e-6, ge=0)
    lr_warmup_steps: int = Field(500, ge=0)
    inference_seed: int = Field(0, description="seed of the sampling noise, reset each episode")
    action_normalization: ActionNormalization = Field("minmax", description="per-dimension range -> [-1, 1]")

    @model_validator(mode="after")
    def _horizons(self) -> DiffusionConfig:
        if self.action_horizon > self.seq_length:
            raise ValueError(f"action_horizon {self.action_horizon} > seq_length {self.seq_length}")
        if any(d % self.n_groups for d in self.down_dims):
            raise ValueError(f"down_dims {self.down_dims} must be multiples of n_groups {self.n_groups}")
        return self


class SinusoidalPosEmb(nn.Module):
    """``emb(k) = [sin(k ω_i), cos(k ω_i)]``, ``ω_i = 10000^(-i/(d/2-1))`` (Vaswani et al., 2017)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, k: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        freqs = torch.exp(torch.arange(half, device=k.device) * -(math.log(10000) / max(1, half - 1)))
        args = k.float()[:, None] * freqs[None]
        return torch.cat([args.sin(), args.cos()], dim=-1)


class Conv1dBlock(nn.Sequential):
    """Conv1d -> GroupNorm -> Mish."""

    def __init__(self, in_ch: int, out_ch: int, kernel_size: int, n_groups: int) -> None:
        super().__init__(
            nn.Conv1d(in_ch, out_ch, kernel_size, padding=kernel_size // 2), nn.GroupNorm(n_groups, out_ch), nn.Mish()
        )


class FiLMResBlock1D(nn.Module):
    """Two conv blocks; the first's output is modulated ``γ(c) ⊙ h + β(c)``; residual 1×1 conv."""

    def __init__(self, in_ch: int, out_ch: int, cond_dim: int, kernel_size: int, n_groups: int) -> None:
        super().__init__()
        self.block1 = Conv1dBlock(in_ch, out_ch, kernel_size, n_groups)
        self.block2 = Conv1dBlock(out_ch, out_ch, kernel_size, n_groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * out_ch))
        self.residual = nn.Conv1d(in_ch, out_ch, 1) if in_ch != out_ch else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        gamma, beta = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
        h = gamma * self.block1(x) + beta
        return self.block2(h) + self.residual(x)


class ConditionalUnet1D(nn.Module):
    """ε_θ(aᵏ, k, c): a U-Net over the time axis of (B, T_p, action_dim) sequences (Chi et al., Fig. 3)."""

    def __init__(
        self,
        action_dim: int,
        cond_dim: int,
        down_dims: tuple[int, ...],
        step_embed_dim: int,
        kernel_size: int,
        n_groups: int,
    ) -> None:
        super().__init__()
        self.step_encoder = nn.Sequential(
            SinusoidalPosEmb(step_embed_dim),
            nn.Linear(step_embed_dim, 4 * step_embed_dim),
            nn.Mish(),
            nn.Linear(4 * step_embed_dim, step_embed_dim),
        )
        cdim = step_embed_dim + cond_dim
        dims = [action_dim, *down_dims]
        pairs = list(itertools.pairwise(dims))

        def res(i: int, o: int) -> FiLMResBlock1D:
            return FiLMResBlock1D(i, o, cdim, kernel_size, n_groups)

        self.down = nn.ModuleList()
        for idx, (i, o) in enumerate(pairs):
            last = idx == len(pairs) - 1
            down = nn.Conv1d(o, o, 3, 2, 1) if not last else nn.Identity()
            self.down.append(nn.ModuleList([res(i, o), res(o, o), down]))
        mid = down_dims[-1]
        self.mid = nn.ModuleList([res(mid, mid), res(mid, mid)])
        self.up = nn.ModuleList()
        for i, o in reversed(pairs[1:]):  # every level but the deepest was downsampled once
            self.up.append(nn.ModuleList([res(2 * o, i), res(i, i), nn.ConvTranspose1d(i, i, 4, 2, 1)]))
        start = down_dims[0]
        self.final = nn.Sequential(Conv1dBlock(start, start, kernel_size, n_groups), nn.Conv1d(start, action_dim, 1))

    def forward(self, sample: torch.Tensor, k: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """(B, T, A) noisy actions, (B,) diffusion steps, (B, cond_dim) -> (B, T, A) predicted noise."""
        x = sample.transpose(1, 2)
        c = torch.cat([self.step_encoder(k.expand(sample.shape[0])), cond], dim=-1)
        skips = []
        for r1, r2, down in self.down:
            x = r2(r1(x, c), c)
            skips.append(x)
            x = down(x)
        for r in self.mid:
            x = r(x, c)
        for r1, r2, up in self.up:
            x = torch.cat([x, skips.pop()], dim=1)
            x = up(r2(r1(x, c), c))
        return self.final(x).transpose(1, 2)


class DiffusionModel(nn.Module):
    """Observation encoder, action scaling and noise-prediction U-Net (one module, so EMA averages them)."""

    def __init__(self, config: DiffusionConfig, spec: ObsSpec) -> None:
        super().__init__()
        image = ImageEncoder(
            spec.image_size,
            config.encoder,
            config.pool,
            config.image_feature_dim,
            config.crop_fraction,
            config.conv_channels,
            camera_fovy=spec.camera_fovy if spec.camera != "none" else None,
        )
        self.obs_encoder = ObsEncoder(spec, image)
        self.actions = ActionNormalizer(spec.action_dim, config.action_normalization)
        self.unet = ConditionalUnet1D(
            spec.action_dim,
            config.frame_stack * self.obs_encoder.out_dim,
            config.down_dims,
            config.diffusion_step_embed_dim,
            config.kernel_size,
            config.n_groups,
        )

    def condition(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Obs (B, T_o, ...) -> global conditioning (B, T_o · feature_dim)."""
        return self.obs_encoder(obs).flatten(1)


@dataclass
class _Episode:
    """One slot's rollout state: its last T_o observations, the actions left to execute, its noise."""

    obs: deque[dict[str, np.ndarray]]
    queue: deque[np.ndarray]
    generator: torch.Generator


class DiffusionPolicy(Policy):
    """Diffusion Policy with a CNN U-Net, DDPM training, DDPM (or DDIM) sampling and EMA weights."""

    family = "diffusion"
    future_images = False  # its loss sees no frame after the current step
    camera_inputs = frozenset({"plucker"})
    acting_settings = frozenset({"action_horizon", "n_inference_steps", "sampler", "inference_seed"})
    config_class = DiffusionConfig
    config: DiffusionConfig

    def __init__(self, config: DiffusionConfig, spec: ObsSpec, device: str = "cpu") -> None:
        super().__init__(config, spec, device)
        DDPMScheduler, DDIMScheduler = _schedulers()
        self.model = DiffusionModel(config, spec).to(self.device)
        self.ema_model = copy.deepcopy(self.model).eval()
        self.ema = EMA(self.model, self.ema_model, config.ema_decay)
        schedule = {
            "num_train_timesteps": config.n_diffusion_steps_train,
            "beta_schedule": config.beta_schedule,
            "clip_sample": True,
            "prediction_type": "epsilon",
        }
        self.noise_scheduler = DDPMScheduler(**schedule)
        if config.sampler == "ddpm":
            self.sampler, self._step_options = DDPMScheduler(**schedule), {}
        else:
            self.sampler, self._step_options = DDIMScheduler(**schedule, set_alpha_to_one=True), {"eta": 0.0}
        self.sampler.set_timesteps(config.n_inference_steps)
        self.optimizer = torch.optim.AdamW(
            self.model.parameters(), lr=config.learning_rate, betas=(0.95, 0.999), weight_decay=config.weight_decay
        )
        warmup = config.lr_warmup_steps
        self.lr_schedule = torch.optim.lr_scheduler.LambdaLR(
            self.optimizer, lambda step: min(1.0, (step + 1) / warmup) if warmup else 1.0
        )
        self.n_plans = 0  # how many times act() ran the denoiser (tests count re-planning)
        self.reset()

    # ----------------------------------------------------------------- training
    def _loss(self, model: DiffusionModel, batch: dict[str, Any], generator: torch.Generator | None) -> torch.Tensor:
        """ε-prediction MSE; noise and diffusion steps drawn from ``generator``."""
        c = self.config
        t = c.frame_stack - 1
        obs = {k: v[:, : c.frame_stack] for k, v in batch["obs"].items()}
        actions = model.actions.normalize(batch["actions"][:, t : t + c.seq_length])
        cond = model.condition(obs)
        noise = torch.randn(actions.shape, generator=generator, device=self.device)
        steps = torch.randint(
            0, c.n_diffusion_steps_train, (actions.shape[0],), generator=generator, device=self.device
        )
        noisy = self.noise_scheduler.add_noise(actions, noise, steps)
        return F.mse_loss(model.unet(noisy, steps, cond).float(), noise)  # float32 under bf16 too

    def train_step(self, batch: dict[str, Any]) -> float:
        batch = batch_to_device(batch, self.device)
        self.model.train()
        self.model.obs_encoder.low_dim.observe(batch["obs"])
        self.model.actions.observe(batch["actions"])
        loss = self._loss(self.model, batch, None)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.lr_schedule.step()
        self.ema.update()
        return float(loss.detach())

    @torch.no_grad()
    def loss(self, batch: dict[str, Any]) -> float:
        """The loss of the EMA weights (those that act) with noise from a fixed seed."""
        generator = torch.Generator(device=self.device).manual_seed(0)
        return float(self._loss(self.ema_model.eval(), batch_to_device(batch, self.device), generator))

    # ----------------------------------------------------------------- acting
    def new_episode(self) -> _Episode:
        generator = torch.Generator(device=self.device).manual_seed(self.config.inference_seed)
        return _Episode(deque(maxlen=self.config.frame_stack), deque(), generator)

    @torch.no_grad()
    def plan(self, obs: dict[str, torch.Tensor], generators: list[torch.Generator]) -> torch.Tensor:
        """Reverse diffusion from Gaussian noise, row ``i`` drawn from ``generators[i]`` (its episode's):
        obs (B, T_o, ...) -> actions (B, T_p, action_dim) in the environment's units."""
        model = self.ema_model.eval()
        cond = model.condition(obs)
        shape = (1, self.config.seq_length, self.spec.action_dim)
        sample = torch.cat([torch.randn(shape, generator=g, device=self.device) for g in generators])
        for k in self.sampler.timesteps:
            eps = model.unet(sample, k.to(self.device).reshape(1), cond)
            # diffusers draws row i of the step's noise from generators[i] when given a list
            step = self.sampler.step(eps, int(k), sample, generator=generators, **self._step_options)
            sample = step.prev_sample
        self.n_plans += 1
        return model.actions.unnormalize(sample.clamp(-1, 1))

    @torch.no_grad()
    def act_episodes(self, obs: dict[str, np.ndarray], episodes: list[_Episode]) -> np.ndarray:
        """Each slot pops its own action queue; the slots whose queue ran out re-plan together."""
        keys = self.spec.obs_keys
        for i, episode in enumerate(episodes):
            episode.obs.append({k: np.asarray(obs[k][i]) for k in keys})
            while len(episode.obs) < self.config.frame_stack:  # episode start: repeat the first frame
                episode.obs.appendleft(episode.obs[0])
        empty = [e for e in episodes if not e.queue]
        if empty:
            stacked = {k: torch.as_tensor(np.stack([np.stack([o[k] for o in e.obs]) for e in empty])) for k in keys}
            plans = self.plan(batch_to_device({"obs": stacked}, self.device)["obs"], [e.generator for e in empty])
            for episode, actions in zip(empty, plans.cpu().numpy(), strict=True):
                episode.queue.extend(actions[: self.config.action_horizon])
        return np.clip(np.stack([e.queue.popleft() for e in episodes]), -1.0, 1.0).astype(np.float32)

    # ----------------------------------------------------------------- checkpoints
    def optimizers(self) -> list[torch.optim.Optimizer]:
        return [self.optimizer]

    def state_dict(self) -> dict[str, Any]:
        """Online and EMA weights (with the low-dim statistics); like the optimizer, the EMA step is not kept."""
        return {"model": self.model.state_dict(), "ema": self.ema_model.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore both weight sets; further training (a fine-tune) restarts the EMA warm-up from the online ones."""
        self.model.load_state_dict(state["model"])
        self.ema_model.load_state_dict(state["ema"])
        self.ema.step = 0

    def training_state(self) -> dict[str, Any]:
        """The optimizer's state, the warm-up schedule's position and the EMA's step count."""
        return {**super().training_state(), "lr_schedule": self.lr_schedule.state_dict(), "ema_step": self.ema.step}

    def load_training_state(self, state: dict[str, Any]) -> None:
        super().load_training_state(state)
        self.lr_schedule.load_state_dict(state["lr_schedule"])
        self.ema.step = int(state["ema_step"])


# cpu: ~190 samples/s at 84 px with one torch thread here: 50 Lift demos (~2,600 samples) × 20 epochs ≈ 4–5 min
# (one thread: see execution.torch_threads for what two cost on a shared 2-core machine). paper: the paper's
# settings, for GPUs.
PRESETS: dict[str, dict[str, Any]] = {
    "cpu": {
        "encoder": "small_conv",
        "conv_channels": 32,
        "image_feature_dim": 64,
        "down_dims": (64, 128),
        "diffusion_step_embed_dim": 64,
        "kernel_size": 5,
        "batch_size": 32,
        "learning_rate": 3e-4,
        "epochs": 20,
        "lr_warmup_steps": 50,
        "ema_decay": 0.999,
        "n_inference_steps": 10,
    },
    "paper": {
        "encoder": "resnet18_gn",
        "down_dims": (256, 512, 1024),
        "diffusion_step_embed_dim": 256,
        "batch_size": 64,
        "learning_rate": 1e-4,
        "epochs": 3000,
        "lr_warmup_steps": 500,
        "ema_decay": 0.9999,
        "n_diffusion_steps_train": 100,
        "n_inference_steps": 100,
    },
    # a network of a few thousand weights, for tests and smoke runs (never a benchmark's preset)
    "tiny": {
        "encoder": "small_conv",
        "conv_channels": 8,
        "image_feature_dim": 16,
        "down_dims": (32, 64),
        "diffusion_step_embed_dim": 32,
        "kernel_size": 3,
        "n_inference_steps": 4,
        "seq_length": 8,
        "action_horizon": 4,
        "lr_warmup_steps": 0,
        "batch_size": 32,  # memorizes 3 Lift demos in 1,000 steps (batch 8 did not, at lr 1e-3 or 3e-3)
        "learning_rate": 1e-3,
        "ema_decay": 0.9,
    },
}

FAMILIES = {"diffusion": Family("diffusion", DiffusionPolicy, PRESETS)}
