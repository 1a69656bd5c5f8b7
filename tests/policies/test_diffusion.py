"""Diffusion Policy: learns, is deterministic where it must be, saves/reloads, re-plans every T_a steps."""

import math

import numpy as np
import pytest
import torch

from vantage.errors import VantageError
from vantage.policies import get_family
from vantage.policies.diffusion import ConditionalUnet1D, DiffusionPolicy
from vantage.policies.encoders import batch_to_device


def tiny_policy(spec, **overrides) -> DiffusionPolicy:
    config = get_family("diffusion").config("tiny", overrides)
    return DiffusionPolicy(config, spec)


def test_unet_keeps_the_sequence_shape():
    torch.manual_seed(0)
    unet = ConditionalUnet1D(7, 10, (16, 32, 64), 16, 3, 8)
    x = torch.randn(2, 16, 7)
    out = unet(x, torch.tensor([3, 50]), torch.randn(2, 10))
    assert out.shape == x.shape


def test_loss_goes_down_on_a_fixed_batch(spec, make_batch):
    policy = tiny_policy(spec)
    batch = make_batch(policy.config)
    before = policy.loss(batch)
    assert policy.loss(batch) == before  # deterministic, and it updates nothing
    for _ in range(150):  # ε-prediction loss plateaus for ~50 steps, then falls
        policy.train_step(batch)
    after = policy.loss(batch)
    assert after < 0.8 * before, (before, after)


def test_save_and_reload_give_identical_actions(spec, make_batch, obs_sequence):
    policy = tiny_policy(spec)
    batch = make_batch(policy.config)
    for _ in range(3):
        policy.train_step(batch)
    torch.manual_seed(1)  # the copy starts from other weights
    copy = tiny_policy(spec)
    copy.load_state_dict(policy.state_dict())
    observations = obs_sequence(batch, 6)
    for p in (policy, copy):
        p.reset()
    ours = np.stack([policy.act(o) for o in observations])
    theirs = np.stack([copy.act(o) for o in observations])
    np.testing.assert_array_equal(ours, theirs)
    assert ours.shape == (6, 7) and ours.dtype == np.float32
    assert np.all(np.abs(ours) <= 1.0)
    assert policy.loss(batch) == copy.loss(batch)


def test_replans_every_action_horizon(spec, make_batch, obs_sequence):
    policy = tiny_policy(spec, action_horizon=3)
    observations = obs_sequence(make_batch(policy.config, batch_size=2), 10)
    policy.reset()
    for i, obs in enumerate(observations):
        action = policy.act(obs)
        assert action.shape == (7,)
        assert policy.n_plans == i // 3 + 1
    assert policy.n_plans == math.ceil(10 / 3)
    policy.reset()  # a new episode drops the rest of the queue and the frame history
    policy.act(observations[0])
    assert policy.n_plans == math.ceil(10 / 3) + 1
    assert len(policy._slots[0].obs) == policy.config.frame_stack


def test_episode_start_repeats_the_first_frame(spec, make_batch, obs_sequence):
    """After reset, the first plan sees the first observation twice (as the dataset pads)."""
    policy = tiny_policy(spec)
    obs = obs_sequence(make_batch(policy.config, batch_size=1), 1)[0]
    policy.reset()
    first = policy.act(obs)
    policy.reset()
    stacked = {k: torch.as_tensor(np.stack([obs[k], obs[k]]))[None] for k in obs}
    expected = policy.plan(stacked, [policy.new_episode().generator])[0, 0].numpy()
    np.testing.assert_array_equal(first, expected)


def test_config_errors():
    family = get_family("diffusion")
    with pytest.raises(VantageError, match="bogus"):
        family.config("cpu", {"bogus": 1})
    with pytest.raises(VantageError, match="action_horizon"):
        family.config("cpu", {"action_horizon": 20, "seq_length": 16})
    with pytest.raises(VantageError, match="unknown preset"):
        family.config("gpu")


def test_presets():
    family = get_family("diffusion")
    cpu, paper = family.config("cpu"), family.config("paper")
    assert (cpu.frame_stack, cpu.seq_length, cpu.action_horizon) == (2, 16, 8)
    assert cpu.encoder == "small_conv"
    assert paper.encoder == "resnet18_gn" and paper.down_dims == (256, 512, 1024)
    assert paper.n_diffusion_steps_train == 100


def test_paper_preset_computes_a_loss(spec, make_batch):
    """ResNet-18 GN + the paper's U-Net build and run on real observations (no training)."""
    config = get_family("diffusion").config("paper")
    policy = DiffusionPolicy(config, spec)
    assert np.isfinite(policy.loss(make_batch(config, batch_size=2)))


@pytest.mark.parametrize("sampler", ["ddpm", "ddim"])
def test_only_the_ancestral_sampler_draws_noise_after_the_first(spec, make_batch, sampler):
    policy = tiny_policy(spec, sampler=sampler)
    batch = batch_to_device(make_batch(policy.config, batch_size=2), policy.device)
    obs = {k: v[:, : policy.config.frame_stack] for k, v in batch["obs"].items()}
    reference = torch.Generator().manual_seed(0)
    torch.randn((1, policy.config.seq_length, spec.action_dim), generator=reference)  # the initial noise only
    generators = [torch.Generator().manual_seed(0), torch.Generator().manual_seed(0)]
    policy.plan(obs, generators)
    unchanged = torch.equal(generators[0].get_state(), reference.get_state())
    assert unchanged == (sampler == "ddim")  # DDIM (η = 0) is deterministic from its initial noise
