"""Shared encoders: crops, keypoints, GroupNorm ResNet, low-dim statistics, EMA."""

import numpy as np
import pytest
import torch
from torch import nn

from vantage.policies.base import ObsSpec
from vantage.policies.encoders import EMA, Crop, ImageEncoder, LowDimNormalizer, ObsEncoder, ResNet18GN, SpatialSoftmax


def test_crop_is_random_in_training_and_centred_in_eval():
    crop = Crop(10, 0.8)
    x = torch.arange(2 * 3 * 10 * 10, dtype=torch.float32).reshape(2, 3, 10, 10)
    crop.eval()
    torch.testing.assert_close(crop(x), x[..., 1:9, 1:9])
    crop.train()
    out = crop(x)
    assert out.shape == (2, 3, 8, 8)
    top, left = divmod(int(out[0, 0, 0, 0].item()) % 100, 10)  # the window is a contiguous block of x
    torch.testing.assert_close(out[0], x[0, :, top : top + 8, left : left + 8])


def test_spatial_softmax_finds_a_bright_spot():
    head = SpatialSoftmax(1, num_keypoints=1, temperature=0.01)
    with torch.no_grad():
        head.proj.weight.fill_(1.0)
        head.proj.bias.zero_()
    fmap = torch.zeros(1, 1, 5, 5)
    fmap[0, 0, 4, 0] = 10.0  # bottom-left corner: x = -1, y = +1
    torch.testing.assert_close(head(fmap), torch.tensor([[-1.0, 1.0]]), atol=1e-3, rtol=0)


def test_resnet18_uses_group_norm_only():
    net = ResNet18GN()
    assert not any(isinstance(m, nn.BatchNorm2d) for m in net.modules())
    assert net(torch.zeros(1, 3, 84, 84)).shape == (1, 512, 3, 3)


def test_normalizer_statistics_match_numpy():
    spec = ObsSpec(low_dim=(("a", 2), ("b", 1)))
    norm = LowDimNormalizer(spec, fit_batches=2)
    rng = np.random.default_rng(0)
    batches = [{"a": rng.normal(3, 2, (4, 5, 2)), "b": rng.normal(-1, 0.5, (4, 5, 1))} for _ in range(3)]
    torch.testing.assert_close(
        norm(batches[0]), torch.as_tensor(np.concatenate([batches[0]["a"], batches[0]["b"]], -1)).float()
    )
    for batch in batches:
        norm.observe(batch)  # the third is ignored: fit_batches = 2
    x = np.concatenate([np.concatenate([b["a"], b["b"]], -1).reshape(-1, 3) for b in batches[:2]])
    np.testing.assert_allclose(norm.mean.numpy(), x.mean(0))
    np.testing.assert_allclose((norm.m2 / norm.count).sqrt().numpy(), x.std(0))
    assert norm(batches[2]).shape == (4, 5, 3)


def test_obs_encoder_keeps_leading_axes():
    spec = ObsSpec(image_size=16)
    enc = ObsEncoder(spec, ImageEncoder(16, "small_conv", "avg", 8, channels=8))
    obs = {"agentview_image": torch.zeros(2, 3, 16, 16, 3, dtype=torch.uint8)}
    obs |= {k: torch.zeros(2, 3, d) for k, d in spec.low_dim}
    assert enc(obs).shape == (2, 3, 8 + 9)


def test_ema_warms_up_and_tracks():
    model, averaged = nn.Linear(1, 1), nn.Linear(1, 1)
    ema = EMA(model, averaged, decay=0.9)
    assert ema.current_decay() == 0.0  # the first update copies
    with torch.no_grad():
        model.weight.fill_(1.0)
    ema.update()
    assert averaged.weight.item() == pytest.approx(1.0)
    with torch.no_grad():
        model.weight.fill_(2.0)
    d = ema.current_decay()
    ema.update()
    assert averaged.weight.item() == pytest.approx(d * 1.0 + (1 - d) * 2.0)
