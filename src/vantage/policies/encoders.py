"""Image and observation encoders shared by the Diffusion Policy and ACT families.

Two conv trunks map an upright uint8 image (..., H, W, 3) to a feature map (..., C, h, w):

* ``small_conv``: four 3×3 conv + GroupNorm + ReLU layers (CPU presets);
* ``resnet18_gn``: torchvision's ResNet-18 without weights, every BatchNorm replaced by
  GroupNorm(C/16, C) (Chi et al., 2023, §IV-B: BatchNorm with EMA weights is unstable), the
  average pool and classifier removed.

A head turns the map into a vector: spatial softmax (Levine et al., 2016, the expected image
coordinates of K learned keypoints, 2K numbers) or global average pooling.
:class:`ObsEncoder` concatenates that vector with the normalized low-dim observations.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import torch
import torch.nn.functional as F
from torch import nn

from vantage.cameras import CAMERA_KEY
from vantage.errors import VantageError
from vantage.policies.base import ObsSpec
from vantage.policies.camera_input import RAY_CHANNELS, with_rays

EncoderName = Literal["small_conv", "resnet18_gn"]
PoolName = Literal["spatial_softmax", "avg"]


def to_float_chw(images: torch.Tensor) -> torch.Tensor:
    """(..., H, W, 3) uint8 -> (..., 3, H, W) float in [0, 1]."""
    return images.movedim(-1, -3).float() / 255.0


class SmallConv(nn.Module):
    """A four-layer conv net (stride 2, 2, 1, 1): 84 px -> 21×21 maps of ``channels`` features."""

    def __init__(self, channels: int = 32, in_channels: int = 3) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        in_ch = in_channels
        for stride in (2, 2, 1, 1):
            layers += [
                nn.Conv2d(in_ch, channels, 3, stride, 1),
                nn.GroupNorm(max(1, channels // 16), channels),
                nn.ReLU(),
            ]
            in_ch = channels
        self.net = nn.Sequential(*layers)
        self.out_channels = channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ResNet18GN(nn.Module):
    """ResNet-18 (He et al., 2016) with GroupNorm, no pretrained weights: 84 px -> 3×3 maps of 512."""

    def __init__(self, in_channels: int = 3) -> None:
        super().__init__()
        from torchvision.models import resnet18

        net = resnet18(weights=None, norm_layer=lambda c: nn.GroupNorm(c // 16, c))
        if in_channels != 3:  # early fusion: the first convolution takes the extra channels too
            net.conv1 = nn.Conv2d(in_channels, 64, kernel_size=7, stride=2, padding=3, bias=False)
        self.net = nn.Sequential(*list(net.children())[:-2])  # drop avgpool and fc
        self.out_channels = 512

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def make_backbone(name: EncoderName, channels: int = 32, in_channels: int = 3) -> nn.Module:
    """The conv trunk called ``name`` (``channels`` only sizes ``small_conv``) on ``in_channels`` input channels."""
    if name == "small_conv":
        return SmallConv(channels, in_channels)
    if name == "resnet18_gn":
        return ResNet18GN(in_channels)
    raise ValueError(f"unknown image encoder {name!r}")


class SpatialSoftmax(nn.Module):
    """Keypoints of a feature map: softmax over each channel's positions, then expected (x, y).

    ``a = conv1x1(f)`` gives K maps; ``p_k = softmax(a_k / τ)`` over the h·w positions;
    the output is ``(Σ p_k x, Σ p_k y)`` for each k, with x, y in [-1, 1] (2K numbers).
    """

    def __init__(self, in_channels: int, num_keypoints: int = 32, temperature: float = 1.0) -> None:
        super().__init__()
        self.proj = nn.Conv2d(in_channels, num_keypoints, 1)
        self.temperature = temperature
        self.out_dim = 2 * num_keypoints

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        maps = self.proj(features)
        b, k, h, w = maps.shape
        attn = F.softmax(maps.reshape(b, k, h * w) / self.temperature, dim=-1)
        ys, xs = torch.meshgrid(
            torch.linspace(-1, 1, h, device=maps.device), torch.linspace(-1, 1, w, device=maps.device), indexing="ij"
        )
        grid = torch.stack([xs.reshape(-1), ys.reshape(-1)], dim=-1)  # (h*w, 2)
        return (attn @ grid).reshape(b, 2 * k)


class Crop(nn.Module):
    """(N, C, H, W) -> (N, C, size, size): a random window per image in training, the centre in eval (the
    same window for all of an image's channels: a ray map stacked on it is cropped with it)."""

    def __init__(self, image_size: int, fraction: float) -> None:
        super().__init__()
        self.size = min(image_size, max(8, round(image_size * fraction)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, full = x.shape[0], x.shape[-1]
        if self.size >= full:
            return x
        if not self.training:
            top = (full - self.size) // 2
            return x[..., top : top + self.size, top : top + self.size]
        offsets = torch.randint(0, full - self.size + 1, (n, 2), device=x.device)
        rows = offsets[:, :1] + torch.arange(self.size, device=x.device)  # (N, size)
        cols = offsets[:, 1:] + torch.arange(self.size, device=x.device)
        idx = torch.arange(n, device=x.device)[:, None, None]
        return x.permute(0, 2, 3, 1)[idx, rows[:, :, None], cols[:, None, :]].permute(0, 3, 1, 2)


class ImageEncoder(nn.Module):
    """uint8 image (N, H, W, 3) -> feature vector (N, out_dim): trunk, pool head, linear layer.

    In training mode a random ``crop``-sized window is taken (Chi et al.'s augmentation), in
    eval mode the centre one, so a crop never changes eval outputs. With ``camera_fovy`` the encoder takes
    the camera too: the ray map of each image's camera pose (N, 7) is stacked onto its channels first
    (:func:`~vantage.policies.camera_input.with_rays`), so crop and trunk see both.
    """

    def __init__(
        self,
        image_size: int,
        backbone: EncoderName = "small_conv",
        pool: PoolName = "spatial_softmax",
        out_dim: int = 64,
        crop_fraction: float = 1.0,
        channels: int = 32,
        num_keypoints: int = 32,
        camera_fovy: float | None = None,
    ) -> None:
        super().__init__()
        self.camera_fovy = camera_fovy
        self.crop = Crop(image_size, crop_fraction)
        self.backbone = make_backbone(backbone, channels, 3 + (RAY_CHANNELS if camera_fovy is not None else 0))
        c = self.backbone.out_channels
        if pool == "spatial_softmax":
            self.pool: nn.Module = SpatialSoftmax(c, num_keypoints)
            pooled = self.pool.out_dim
        else:
            self.pool = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Flatten())
            pooled = c
        self.fc = nn.Linear(pooled, out_dim)
        self.out_dim = out_dim

    def feature_map(self, images: torch.Tensor, poses: torch.Tensor | None = None) -> torch.Tensor:
        """uint8 (N, H, W, 3) [and camera poses (N, 7)] -> trunk features (N, C, h, w)."""
        return self.backbone(self.crop(self.input_channels(images, poses)))

    def input_channels(self, images: torch.Tensor, poses: torch.Tensor | None) -> torch.Tensor:
        """The trunk's input before the crop: the image in [0, 1], with its ray map for a camera-aware encoder."""
        x = to_float_chw(images)
        if self.camera_fovy is None:
            return x
        if poses is None:
            raise VantageError("this encoder takes the camera: give the camera_pose observation")
        return with_rays(x, poses, self.camera_fovy)

    def forward(self, images: torch.Tensor, poses: torch.Tensor | None = None) -> torch.Tensor:
        return self.fc(self.pool(self.feature_map(images, poses)))


@torch.no_grad()
def add_moments(count: torch.Tensor, mean: torch.Tensor, m2: torch.Tensor, x: torch.Tensor) -> None:
    """Merge the rows of ``x`` (n, d) into running (count, mean, M2) in place (Chan et al., 1979):
    ``δ = x̄_b - x̄_a``, ``x̄ ← x̄_a + δ n_b / n``, ``M2 ← M2_a + M2_b + δ² n_a n_b / n``."""
    n_b, mean_b = x.shape[0], x.mean(0)
    total = count + n_b
    delta = mean_b - mean
    m2 += ((x - mean_b) ** 2).sum(0) + delta**2 * count * n_b / total
    mean += delta * n_b / total
    count.copy_(total)


class LowDimNormalizer(nn.Module):
    """Per-key standardization ``(x - μ) / max(σ, σ_min)`` of low-dim observations.

    The statistics are accumulated over the first ``fit_batches`` training batches (all time
    steps; :func:`add_moments`), then frozen; they are buffers, so they are
    saved and restored with the weights. Before any batch it is the identity.
    """

    def __init__(self, spec: ObsSpec, fit_batches: int = 8, min_std: float = 1e-2) -> None:
        super().__init__()
        self.keys = spec.low_dim_keys
        dim = sum(d for _, d in spec.low_dim)
        self.sizes = [d for _, d in spec.low_dim]
        self.fit_batches = fit_batches
        self.min_std = min_std
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(dim, dtype=torch.float64))
        self.dim = dim

    def concat(self, obs: dict[str, Any]) -> torch.Tensor:
        """The low-dim keys of ``obs`` concatenated on the last axis (float64)."""
        return torch.cat([torch.as_tensor(obs[k]).to(self.mean.device, torch.float64) for k in self.keys], dim=-1)

    @torch.no_grad()
    def observe(self, obs: dict[str, Any]) -> None:
        """Add a training batch to the statistics (a no-op once ``fit_batches`` were seen)."""
        if int(self.batches) >= self.fit_batches:
            return
        add_moments(self.count, self.mean, self.m2, self.concat(obs).reshape(-1, self.dim))
        self.batches += 1

    def forward(self, obs: dict[str, Any]) -> torch.Tensor:
        """Normalized concatenated low-dim obs, float32, shape (..., dim)."""
        x = self.concat(obs)
        if float(self.count) > 0:
            std = (self.m2 / self.count).sqrt().clamp_min(self.min_std)
            x = (x - self.mean) / std
        return x.float()


ActionNormalization = Literal["minmax", "standard", "none"]


class ActionNormalizer(nn.Module):
    """Per-dimension action scaling fitted on the first ``fit_batches`` training batches, then frozen.

    * ``minmax`` maps the observed range to [-1, 1]: ``(a - (max + min)/2) / max((max - min)/2, r_min)``
      (Chi et al., 2023, §IV-C: the DDPM's clipped samples live in [-1, 1], so every dimension must
      use that range; robosuite's OSC deltas use a few percent of it);
    * ``standard`` is ``(a - μ) / max(σ, σ_min)`` (Zhao et al., 2023, ACT's code);
    * ``none`` is the identity.

    The statistics are buffers, saved with the weights, so a fine-tune keeps π0's scaling.
    Before any batch it is the identity.
    """

    def __init__(self, action_dim: int, mode: ActionNormalization, fit_batches: int = 8, floor: float = 1e-2) -> None:
        super().__init__()
        self.mode, self.fit_batches, self.floor = mode, fit_batches, floor
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(action_dim, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(action_dim, dtype=torch.float64))
        self.register_buffer("low", torch.full((action_dim,), math.inf, dtype=torch.float64))
        self.register_buffer("high", torch.full((action_dim,), -math.inf, dtype=torch.float64))

    @torch.no_grad()
    def observe(self, actions: torch.Tensor) -> None:
        """Add a training batch's actions (..., action_dim) (a no-op once ``fit_batches`` were seen)."""
        if self.mode == "none" or int(self.batches) >= self.fit_batches:
            return
        x = actions.detach().reshape(-1, actions.shape[-1]).to(torch.float64)
        add_moments(self.count, self.mean, self.m2, x)
        self.low.copy_(torch.minimum(self.low, x.min(0).values))
        self.high.copy_(torch.maximum(self.high, x.max(0).values))
        self.batches += 1

    def _offset_scale(self) -> tuple[torch.Tensor, torch.Tensor]:
        if self.mode == "minmax":
            return (self.high + self.low) / 2, ((self.high - self.low) / 2).clamp_min(self.floor)
        return self.mean, (self.m2 / self.count).sqrt().clamp_min(self.floor)

    def normalize(self, actions: torch.Tensor) -> torch.Tensor:
        """Environment actions -> the model's units (``minmax``: clamped to [-1, 1])."""
        if self.mode == "none" or float(self.count) == 0:
            return actions
        offset, scale = self._offset_scale()
        out = ((actions.to(torch.float64) - offset) / scale).to(actions.dtype)
        return out.clamp(-1, 1) if self.mode == "minmax" else out

    def unnormalize(self, actions: torch.Tensor) -> torch.Tensor:
        """The model's units -> environment actions."""
        if self.mode == "none" or float(self.count) == 0:
            return actions
        offset, scale = self._offset_scale()
        return (actions.to(torch.float64) * scale + offset).to(actions.dtype)


class ObsEncoder(nn.Module):
    """Observation dict with leading axes (..., ) -> (..., image_dim + low_dim) features."""

    def __init__(self, spec: ObsSpec, image: ImageEncoder) -> None:
        super().__init__()
        self.spec = spec
        self.image = image
        self.low_dim = LowDimNormalizer(spec)
        self.out_dim = image.out_dim + self.low_dim.dim

    def forward(self, obs: dict[str, Any]) -> torch.Tensor:
        images = torch.as_tensor(obs[self.spec.image_key]).to(self.low_dim.mean.device)
        lead = images.shape[:-3]
        poses = None
        if self.spec.camera != "none":
            poses = torch.as_tensor(obs[CAMERA_KEY]).to(images.device).reshape(-1, 7)
        feats = self.image(images.reshape(-1, *images.shape[-3:]), poses).reshape(*lead, -1)
        return torch.cat([feats, self.low_dim(obs)], dim=-1)


def batch_to_device(batch: dict[str, Any], device: torch.device) -> dict[str, Any]:
    """A robomimic batch with its obs and actions as tensors on ``device`` (actions float32)."""
    obs = {k: torch.as_tensor(v).to(device) for k, v in batch["obs"].items()}
    out: dict[str, Any] = {"obs": obs}
    if "actions" in batch:
        out["actions"] = torch.as_tensor(batch["actions"]).to(device, torch.float32)
    return out


class EMA:
    """Exponential moving average of a module's weights (Polyak averaging).

    ``θ_ema ← d θ_ema + (1 - d) θ`` with the warm-up ``d = min(decay, 1 - (1 + step)^-0.75)``
    used by Diffusion Policy (diffusers' ``EMAModel`` with power 0.75); buffers are copied.
    """

    def __init__(self, model: nn.Module, averaged: nn.Module, decay: float, power: float = 0.75) -> None:
        self.model, self.averaged, self.decay, self.power = model, averaged, decay, power
        self.averaged.load_state_dict(model.state_dict())
        self.averaged.requires_grad_(False)
        self.step = 0

    def current_decay(self) -> float:
        return max(0.0, min(self.decay, 1.0 - (1.0 + self.step) ** -self.power))

    @torch.no_grad()
    def update(self) -> None:
        d = self.current_decay()
        for ema_p, p in zip(self.averaged.parameters(), self.model.parameters(), strict=True):
            ema_p.lerp_(p.detach(), 1.0 - d)
        for ema_b, b in zip(self.averaged.buffers(), self.model.buffers(), strict=True):
            ema_b.copy_(b)
        self.step += 1
