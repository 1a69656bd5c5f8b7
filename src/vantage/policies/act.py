"""ACT, Action Chunking with Transformers (Zhao et al., RSS 2023): a CVAE over action chunks.

Encoder ``q_φ(z | s, a_{t:t+k})``: a transformer encoder over the tokens
``[CLS, proj(s), proj(a_t), ..., proj(a_{t+k-1})]``; the CLS output gives ``(μ, log σ²)`` of a
``latent_dim`` Gaussian and ``z = μ + σ ε`` (reparameterization, Kingma & Welling, 2014).

Decoder ``π_θ(a_{t:t+k} | o, s, z)``: a transformer encoder over ``[proj(z), proj(s), image
tokens]`` (the trunk's feature map, one token per cell, with 2-D sinusoidal positions) and a
transformer decoder whose ``k`` learned queries attend to it and are read out as the chunk.

Loss: ``‖â - a‖₁ + β KL(q_φ(z|·) ‖ N(0, I))``, ``β`` = ``kl_weight``, on actions standardized per
dimension (ACT's code: ``(a - μ) / σ``; robosuite's OSC deltas differ in scale by 50×). At inference ``z = 0``
and a chunk is predicted every step; the action executed at step ``t`` is the temporal
ensemble ``Σ_i w_i â_t^{(i)} / Σ_i w_i`` over all chunks that cover ``t``, ``w_i = exp(-m i)``
with ``i = 0`` the oldest chunk.

The ``paper`` preset is the paper's (Zhao et al., Table 6): ResNet-18 (GroupNorm here: no pretrained
BatchNorm statistics), hidden 512, 8 heads, feed-forward 3200, 4 encoder / 7 decoder layers, chunk
k = 100, β = 10, dropout 0.1, AdamW lr 1e-5, batch 8, m = 0.01. Departure: ACT's code leaves the
padded steps past an episode's end out of the L1 loss; here they repeat the last action and count.
The ``cpu`` preset shrinks it for one CPU core (small conv, hidden 128, 2 + 2 layers, chunk 20,
lr 1e-4, batch 32).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from pydantic import Field
from torch import nn

from vantage.cameras import CAMERA_KEY
from vantage.errors import VantageError
from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig, eval_mode
from vantage.policies.camera_input import RAY_CHANNELS, with_rays
from vantage.policies.encoders import (
    ActionNormalization,
    ActionNormalizer,
    Crop,
    EncoderName,
    LowDimNormalizer,
    batch_to_device,
    make_backbone,
    to_float_chw,
)


class ACTConfig(PolicyConfig):
    """ACT settings; defaults are the paper's (Zhao et al., Table 6)."""

    frame_stack: int = Field(1, ge=1, le=1, description="ACT sees the current observation only")
    seq_length: int = Field(100, ge=1, description="chunk size k")
    encoder: EncoderName = "resnet18_gn"
    conv_channels: int = Field(32, ge=1, description="width of the small_conv encoder")
    crop_fraction: float = Field(1.0, gt=0, le=1, description="random-crop side / image side (1 = no crop)")
    token_grid: int | None = Field(None, ge=1, description="average-pool the feature map to this grid (None: keep)")
    hidden_dim: int = Field(512, ge=1)
    n_heads: int = Field(8, ge=1)
    feedforward_dim: int = Field(3200, ge=1)
    n_encoder_layers: int = Field(4, ge=1, description="layers of the decoder's observation encoder")
    n_decoder_layers: int = Field(7, ge=1)
    n_vae_encoder_layers: int = Field(4, ge=1, description="layers of the CVAE encoder q(z | s, a)")
    latent_dim: int = Field(32, ge=1)
    dropout: float = Field(0.1, ge=0, lt=1)
    kl_weight: float = Field(10.0, ge=0)
    temporal_ensemble: bool = Field(True, description="ensemble overlapping chunks (else run each chunk open loop)")
    ensemble_m: float = Field(0.01, ge=0, description="temporal-ensemble weights w_i = exp(-m i)")
    weight_decay: float = Field(1e-4, ge=0)
    action_normalization: ActionNormalization = Field("standard", description="per-dimension (a - μ) / σ")


def sinusoid_table(n: int, dim: int) -> torch.Tensor:
    """1-D sinusoidal positions (n, dim) (Vaswani et al., 2017)."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    freqs = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * -(math.log(10000.0) / dim))
    table = torch.zeros(n, dim)
    table[:, 0::2] = torch.sin(pos * freqs)
    table[:, 1::2] = torch.cos(pos * freqs)[:, : dim // 2]
    return table


def sinusoid_2d(h: int, w: int, dim: int) -> torch.Tensor:
    """2-D sinusoidal positions (h·w, dim): half the channels encode the row, half the column (DETR)."""
    half = dim // 2
    rows = sinusoid_table(h, half)[:, None, :].expand(h, w, half)
    cols = sinusoid_table(w, dim - half)[None, :, :].expand(h, w, dim - half)
    return torch.cat([rows, cols], dim=-1).reshape(h * w, dim)


def transformer_encoder(config: ACTConfig, layers: int) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(
        config.hidden_dim, config.n_heads, config.feedforward_dim, config.dropout, batch_first=True
    )
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


class ACTModel(nn.Module):
    """The CVAE: ``forward(obs, actions)`` returns (chunk, μ, log σ²); without actions z = 0."""

    def __init__(self, config: ACTConfig, spec: ObsSpec) -> None:
        super().__init__()
        d, k = config.hidden_dim, config.seq_length
        self.config = config
        self.spec = spec
        self.crop = Crop(spec.image_size, config.crop_fraction)
        self.camera_fovy = spec.camera_fovy if spec.camera != "none" else None
        rays = RAY_CHANNELS if self.camera_fovy is not None else 0
        self.backbone = make_backbone(config.encoder, config.conv_channels, 3 + rays)
        self.image_proj = nn.Conv2d(self.backbone.out_channels, d, 1)
        self.low_dim = LowDimNormalizer(spec)
        self.actions = ActionNormalizer(spec.action_dim, config.action_normalization)
        # CVAE encoder q(z | s, a)
        self.cls = nn.Parameter(torch.zeros(1, 1, d))
        self.vae_state_proj = nn.Linear(self.low_dim.dim, d)
        self.vae_action_proj = nn.Linear(spec.action_dim, d)
        self.vae_encoder = transformer_encoder(config, config.n_vae_encoder_layers)
        self.latent_head = nn.Linear(d, 2 * config.latent_dim)
        self.register_buffer("vae_pos", sinusoid_table(k + 2, d)[None], persistent=False)
        # decoder p(a | o, s, z)
        self.latent_proj = nn.Linear(config.latent_dim, d)
        self.state_proj = nn.Linear(self.low_dim.dim, d)
        self.extra_pos = nn.Parameter(torch.zeros(1, 2, d))  # learned positions of the z and state tokens
        self.encoder = transformer_encoder(config, config.n_encoder_layers)
        layer = nn.TransformerDecoderLayer(d, config.n_heads, config.feedforward_dim, config.dropout, batch_first=True)
        self.decoder = nn.TransformerDecoder(layer, config.n_decoder_layers)
        self.queries = nn.Parameter(torch.randn(1, k, d) * 0.02)
        self.action_head = nn.Linear(d, spec.action_dim)
        nn.init.normal_(self.cls, std=0.02)
        nn.init.normal_(self.extra_pos, std=0.02)

    def image_tokens(self, images: torch.Tensor, poses: torch.Tensor | None = None) -> torch.Tensor:
        """(B, H, W, 3) uint8 [and camera poses (B, 7)] -> (B, h·w, d) tokens with 2-D sinusoidal positions
        added; a camera-aware model stacks the ray map on the image before the crop (early fusion)."""
        x = to_float_chw(images)
        if self.camera_fovy is not None:
            if poses is None:
                raise VantageError("this ACT takes the camera: give the camera_pose observation")
            x = with_rays(x, poses, self.camera_fovy)
        fmap = self.backbone(self.crop(x))
        if self.config.token_grid:
            fmap = F.adaptive_avg_pool2d(fmap, self.config.token_grid)
        fmap = self.image_proj(fmap)
        _, d, h, w = fmap.shape
        pos = sinusoid_2d(h, w, d).to(fmap.device)
        return fmap.flatten(2).transpose(1, 2) + pos

    def encode_latent(self, state: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """q(z | s, a): (B, dim), (B, k, A) -> μ, log σ² (B, latent_dim)."""
        b = state.shape[0]
        tokens = torch.cat(
            [self.cls.expand(b, -1, -1), self.vae_state_proj(state)[:, None], self.vae_action_proj(actions)], 1
        )
        out = self.vae_encoder(tokens + self.vae_pos[:, : tokens.shape[1]])
        mu, logvar = self.latent_head(out[:, 0]).chunk(2, dim=-1)
        return mu, logvar

    def forward(
        self,
        obs: dict[str, torch.Tensor],
        actions: torch.Tensor | None = None,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
        """Obs of one step (B, ...) [and target chunk (B, k, A)] -> chunk (B, k, A), μ, log σ².

        With ``actions`` z is sampled from q(z | s, a) (noise from ``generator``); without, z = 0.
        """
        state = self.low_dim(obs)
        b = state.shape[0]
        if actions is not None:
            mu, logvar = self.encode_latent(state, actions)
            z = mu + (0.5 * logvar).exp() * torch.randn(mu.shape, generator=generator, device=mu.device)
        else:
            mu = logvar = None
            z = torch.zeros(b, self.config.latent_dim, device=state.device)
        extra = torch.stack([self.latent_proj(z), self.state_proj(state)], 1) + self.extra_pos
        memory = self.encoder(torch.cat([extra, self.image_tokens(obs[self.spec.image_key], obs.get(CAMERA_KEY))], 1))
        out = self.decoder(self.queries.expand(b, -1, -1), memory)
        return self.action_head(out), mu, logvar


def kl_standard_normal(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(μ, σ²) ‖ N(0, I)) = ½ Σ (μ² + σ² - log σ² - 1), summed over z, averaged over the batch.

    Always in float32: near log σ² = 0, σ² - log σ² - 1 ≈ (log σ²)²/2 is the difference of numbers near 1,
    which bfloat16 (8 bits of mantissa, as a bf16 step's linear layers return it) rounds to noise, and
    the KL goes negative (-0.009 at the end of a bf16 π0 trained before this)."""
    mu, logvar = mu.float(), logvar.float()
    return 0.5 * (mu.pow(2) + logvar.exp() - logvar - 1).sum(-1).mean()


class TemporalEnsembler:
    """Averages the predictions of every live chunk for the current step, ``w_i = exp(-m i)``.

    ``i`` counts chunks from the oldest (i = 0) that still covers the step, as in ACT's code:
    with m > 0 older predictions weigh more, which smooths the executed actions.
    """

    def __init__(self, m: float) -> None:
        self.m = m
        self.reset()

    def reset(self) -> None:
        self.step = 0
        self.chunks: deque[tuple[int, np.ndarray]] = deque()  # (start step, (k, A) chunk)

    def update(self, chunk: np.ndarray) -> np.ndarray:
        """Add the chunk predicted at this step; return the ensembled action for this step."""
        self.chunks.append((self.step, np.asarray(chunk, dtype=np.float64)))
        while self.step - self.chunks[0][0] >= len(self.chunks[0][1]):
            self.chunks.popleft()
        preds = np.stack([c[self.step - start] for start, c in self.chunks])  # oldest first
        weights = np.exp(-self.m * np.arange(len(preds)))
        self.step += 1
        return (weights[:, None] * preds).sum(0) / weights.sum()


@dataclass
class _Episode:
    """One slot's rollout state: its temporal ensemble, or the rest of its chunk when not ensembling."""

    ensembler: TemporalEnsembler
    queue: deque[np.ndarray]


class ACTPolicy(Policy):
    """ACT: L1 + β·KL training, z = 0 at inference, temporal ensembling over chunks."""

    family = "act"
    future_images = False  # its loss sees no frame after the current step
    camera_inputs = frozenset({"plucker"})
    acting_settings = frozenset({"temporal_ensemble", "ensemble_m"})
    config_class = ACTConfig
    config: ACTConfig

    def __init__(self, config: ACTConfig, spec: ObsSpec, device: str = "cpu") -> None:
        super().__init__(config, spec, device)
        self.model = ACTModel(config, spec).to(self.device)
        self.optimizer = torch.optim.AdamW(
            self.model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
        )
        self.n_chunks = 0  # chunks predicted by act() (tests count them)
        self.reset()

    def _loss(self, batch: dict[str, Any], generator: torch.Generator | None = None) -> torch.Tensor:
        obs = {k: v[:, 0] for k, v in batch["obs"].items()}  # frame_stack = 1: index 0 is the current step
        target = self.model.actions.normalize(batch["actions"][:, : self.config.seq_length])
        pred, mu, logvar = self.model(obs, target, generator)
        assert mu is not None and logvar is not None
        l1, kl = F.l1_loss(pred.float(), target), kl_standard_normal(mu, logvar)  # float32 under bf16 too
        self.loss_terms = {"l1": float(l1.detach()), "kl": float(kl.detach())}
        return l1 + self.config.kl_weight * kl

    def train_step(self, batch: dict[str, Any]) -> float:
        batch = batch_to_device(batch, self.device)
        self.model.train()
        self.model.low_dim.observe(batch["obs"])
        self.model.actions.observe(batch["actions"])
        loss = self._loss(batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return float(loss.detach())

    @torch.no_grad()
    def loss(self, batch: dict[str, Any]) -> float:
        """L1 + β·KL in eval mode (no dropout), the latent sample drawn with a fixed seed."""
        self.model.eval()
        generator = torch.Generator(device=self.device).manual_seed(0)
        return float(self._loss(batch_to_device(batch, self.device), generator))

    def new_episode(self) -> _Episode:
        return _Episode(TemporalEnsembler(self.config.ensemble_m), deque())

    @torch.no_grad()
    def predict_chunks(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The chunks (B, k, action_dim) for a batch of observations (B, ...), z = 0."""
        eval_mode(self.model)
        tensors = {k: torch.as_tensor(np.asarray(obs[k])) for k in self.spec.obs_keys}
        batch = batch_to_device({"obs": tensors}, self.device)
        chunks, _, _ = self.model(batch["obs"])
        self.n_chunks += len(chunks)
        return self.model.actions.unnormalize(chunks).cpu().numpy()

    @torch.no_grad()
    def act_episodes(self, obs: dict[str, np.ndarray], episodes: list[_Episode]) -> np.ndarray:
        """With temporal ensembling every slot predicts a chunk each step (one batched call); without
        it, only the slots whose chunk is used up do."""
        if self.config.temporal_ensemble:
            chunks = self.predict_chunks(obs)
            actions = [e.ensembler.update(chunk) for e, chunk in zip(episodes, chunks, strict=True)]
        else:
            empty = [i for i, e in enumerate(episodes) if not e.queue]
            if empty:
                chunks = self.predict_chunks({k: np.asarray(obs[k])[empty] for k in self.spec.obs_keys})
                for i, chunk in zip(empty, chunks, strict=True):
                    episodes[i].queue.extend(chunk)
            actions = [e.queue.popleft() for e in episodes]
        return np.clip(np.stack(actions), -1.0, 1.0).astype(np.float32)

    def optimizers(self) -> list[torch.optim.Optimizer]:
        return [self.optimizer]

    def state_dict(self) -> dict[str, Any]:
        return {"model": self.model.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])


# cpu: ~150 samples/s at 84 px with one torch thread here: 50 Lift demos (~2,600 samples) × 15 epochs ≈ 4–5 min
# (one thread: see execution.torch_threads for what two cost on a shared 2-core machine). paper: the paper's
# settings, for GPUs.
PRESETS: dict[str, dict[str, Any]] = {
    "cpu": {
        "encoder": "small_conv",
        "conv_channels": 32,
        "token_grid": 5,
        "hidden_dim": 128,
        "n_heads": 4,
        "feedforward_dim": 512,
        "n_encoder_layers": 2,
        "n_decoder_layers": 2,
        "n_vae_encoder_layers": 2,
        "seq_length": 20,
        "kl_weight": 10.0,
        "batch_size": 32,
        "learning_rate": 1e-4,
        "epochs": 15,
    },
    "paper": {
        "encoder": "resnet18_gn",
        "hidden_dim": 512,
        "n_heads": 8,
        "feedforward_dim": 3200,
        "n_encoder_layers": 4,
        "n_decoder_layers": 7,
        "n_vae_encoder_layers": 4,
        "seq_length": 100,
        "kl_weight": 10.0,
        "batch_size": 8,
        "learning_rate": 1e-5,
        "epochs": 2000,
    },
    # a network of a few thousand weights, for tests and smoke runs (never a benchmark's preset)
    "tiny": {
        "encoder": "small_conv",
        "conv_channels": 8,
        "token_grid": 2,
        "hidden_dim": 32,
        "n_heads": 2,
        "feedforward_dim": 64,
        "n_encoder_layers": 1,
        "n_decoder_layers": 1,
        "n_vae_encoder_layers": 1,
        "latent_dim": 8,
        "seq_length": 5,
        "batch_size": 8,
        "learning_rate": 1e-3,
    },
}

#: the shape BC's fine-tune probe chose (warm-up + cosine over 3 epochs), at π0's own rate;
#: experiments/finetune/finetune.py --family act measures it on five views
FINETUNE_PRESETS: dict[str, dict[str, Any]] = {"cpu": {"warmup_steps": 100, "schedule": "cosine", "epochs": 3}}

FAMILIES = {"act": Family("act", ACTPolicy, PRESETS, FINETUNE_PRESETS)}
