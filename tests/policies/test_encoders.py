"""Shared encoders: crops, keypoints, GroupNorm ResNet, low-dim statistics, EMA."""

import numpy as np
import pytest
import torch
from torch import nn

from vantage.policies.base import ObsSpec
from vantage.policies.encoders import (
    EMA,
    ActionNormalizer,
    Crop,
    ImageEncoder,
    LowDimNormalizer,
    ObsEncoder,
    ResNet18GN,
    SpatialSoftmax,
)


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


def _osc_like_actions(rng: np.random.Generator, n: int) -> torch.Tensor:
    """Actions like robosuite's OSC deltas: dimensions whose scales differ by 50×, gripper ±1."""
    scales = torch.tensor([0.2, 0.05, 0.25, 0.01, 0.05, 0.15])
    arm = torch.as_tensor(rng.normal(size=(n, 4, 6)), dtype=torch.float32) * scales
    gripper = torch.as_tensor(rng.choice([-1.0, 1.0], size=(n, 4, 1)), dtype=torch.float32)
    return torch.cat([arm, gripper], -1)


def test_minmax_action_scaling_spans_minus_one_to_one_and_inverts():
    norm = ActionNormalizer(7, "minmax", fit_batches=2)
    rng = np.random.default_rng(0)
    batches = [_osc_like_actions(rng, 16) for _ in range(3)]
    torch.testing.assert_close(norm.normalize(batches[0]), batches[0])  # the identity before any batch
    for batch in batches:
        norm.observe(batch)  # the third is ignored: fit_batches = 2
    seen = torch.cat(batches[:2]).reshape(-1, 7)
    scaled = norm.normalize(seen)
    torch.testing.assert_close(scaled.amin(0), -torch.ones(7))
    torch.testing.assert_close(scaled.amax(0), torch.ones(7))
    torch.testing.assert_close(norm.unnormalize(scaled), seen, atol=1e-6, rtol=0)
    assert norm.normalize(10 * seen).abs().max() <= 1  # outside the fitted range: clamped


def test_standard_action_scaling_matches_numpy_and_none_is_the_identity():
    rng = np.random.default_rng(1)
    actions = _osc_like_actions(rng, 32)
    norm = ActionNormalizer(7, "standard", fit_batches=1)
    norm.observe(actions)
    x = actions.reshape(-1, 7).double().numpy()
    scaled = norm.normalize(actions).reshape(-1, 7).double().numpy()
    np.testing.assert_allclose(scaled.mean(0), 0, atol=1e-5)
    np.testing.assert_allclose(scaled.std(0), x.std(0) / np.maximum(x.std(0), norm.floor), atol=1e-4)
    torch.testing.assert_close(norm.unnormalize(norm.normalize(actions)), actions, atol=1e-6, rtol=0)
    identity = ActionNormalizer(7, "none")
    identity.observe(actions)
    torch.testing.assert_close(identity.normalize(actions), actions)


def test_action_scaling_is_kept_in_the_state_dict():
    norm = ActionNormalizer(7, "minmax", fit_batches=1)
    norm.observe(_osc_like_actions(np.random.default_rng(2), 8))
    copy = ActionNormalizer(7, "minmax", fit_batches=1)
    copy.load_state_dict(norm.state_dict())
    actions = _osc_like_actions(np.random.default_rng(3), 4)
    copy.observe(actions)  # already fitted: a no-op (a fine-tune keeps π0's scaling)
    torch.testing.assert_close(copy.normalize(actions), norm.normalize(actions))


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
