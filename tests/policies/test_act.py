"""ACT: learns, saves/reloads, ensembles overlapping chunks with exp(-m i) weights, resets."""

import math

import numpy as np
import pytest
import torch

from vantage.errors import VantageError
from vantage.policies import get_family
from vantage.policies.act import ACTPolicy, TemporalEnsembler, kl_standard_normal


def tiny_policy(spec, **overrides) -> ACTPolicy:
    return ACTPolicy(get_family("act").config("tiny", overrides), spec)


@pytest.mark.parametrize("kl_weight", [10.0, 0.0])  # 0: the L1 reconstruction alone must fall too
def test_loss_goes_down_on_a_fixed_batch(spec, make_batch, kl_weight):
    policy = tiny_policy(spec, kl_weight=kl_weight)
    batch = make_batch(policy.config)
    policy.model.actions.observe(batch["actions"])  # the loss is in standardized units from the first step on
    before = policy.loss(batch)
    assert policy.loss(batch) == before  # deterministic, and it updates nothing
    for _ in range(60):
        policy.train_step(batch)
    after = policy.loss(batch)
    assert after < 0.5 * before, (before, after)


def test_kl_of_the_prior_is_zero():
    mu, logvar = torch.zeros(3, 4), torch.zeros(3, 4)
    assert kl_standard_normal(mu, logvar).item() == 0.0
    # one dimension with μ = 1, σ = 1: ½ μ² = 0.5
    assert kl_standard_normal(torch.tensor([[1.0, 0.0]]), torch.zeros(1, 2)).item() == pytest.approx(0.5)


def test_kl_is_computed_in_float32_from_bfloat16_inputs():
    """A bf16 step's latent head returns bfloat16 μ and log σ²: near log σ² = 0 the KL is a small difference
    of numbers near 1, which bfloat16 would round to noise (and below zero)."""
    generator = torch.Generator().manual_seed(0)
    mu = 0.01 * torch.randn(256, 32, generator=generator)
    logvar = 0.02 * torch.randn(256, 32, generator=generator)
    exact = kl_standard_normal(mu.double(), logvar.double())
    from_bf16 = kl_standard_normal(mu.bfloat16(), logvar.bfloat16())
    assert from_bf16.dtype == torch.float32
    assert from_bf16.item() == pytest.approx(exact.item(), rel=0.05)
    rounded = 0.5 * (mu.bfloat16().pow(2) + logvar.bfloat16().exp() - logvar.bfloat16() - 1).sum(-1).mean()
    assert abs(rounded.item() - exact.item()) > 0.5 * exact.item()  # what the upcast prevents


def test_save_and_reload_give_identical_actions(spec, make_batch, obs_sequence):
    policy = tiny_policy(spec)
    batch = make_batch(policy.config)
    for _ in range(3):
        policy.train_step(batch)
    torch.manual_seed(1)
    copy = tiny_policy(spec)
    copy.load_state_dict(policy.state_dict())
    observations = obs_sequence(batch, 8)
    for p in (policy, copy):
        p.reset()
    ours = np.stack([policy.act(o) for o in observations])
    theirs = np.stack([copy.act(o) for o in observations])
    np.testing.assert_array_equal(ours, theirs)
    assert ours.shape == (8, 7) and ours.dtype == np.float32
    assert np.all(np.abs(ours) <= 1.0)
    assert policy.loss(batch) == copy.loss(batch)


def test_ensembler_by_hand():
    """Chunks of k = 3 constant actions c = 0, 1, 2, 3: step t averages the chunks that cover it."""
    m = math.log(2)  # weights 1, 1/2, 1/4 from the oldest
    ens = TemporalEnsembler(m)
    chunk = [np.full((3, 1), c, dtype=float) for c in range(4)]
    assert ens.update(chunk[0])[0] == 0.0
    assert ens.update(chunk[1])[0] == pytest.approx((0 * 1 + 1 * 0.5) / 1.5)
    assert ens.update(chunk[2])[0] == pytest.approx((0 * 1 + 1 * 0.5 + 2 * 0.25) / 1.75)
    # chunk 0 no longer covers step 3: the oldest live one is chunk 1
    assert ens.update(chunk[3])[0] == pytest.approx((1 * 1 + 2 * 0.5 + 3 * 0.25) / 1.75)
    assert len(ens.chunks) == 3
    ens.reset()
    assert ens.update(chunk[3])[0] == 3.0


def test_ensembler_reads_each_chunk_at_its_own_offset():
    ens = TemporalEnsembler(0.0)  # m = 0: the plain mean
    ramp = np.arange(4, dtype=float)[:, None]  # chunk predicted at step s says "s + i" for step s + i
    outs = [ens.update(ramp + s)[0] for s in range(6)]
    assert outs == pytest.approx(list(range(6)))


def test_act_ensembles_the_predicted_chunks(spec, make_batch, obs_sequence):
    policy = tiny_policy(spec, ensemble_m=0.5)
    observations = obs_sequence(make_batch(policy.config), 4)
    chunks = []
    predict = policy.predict_chunks

    def recording(obs):
        out = predict(obs)
        chunks.append(out[0])
        return out

    policy.predict_chunks = recording
    policy.reset()
    actions = [policy.act(o) for o in observations]
    assert len(chunks) == 4  # a chunk every step
    w = np.exp(-0.5 * np.arange(4))
    expected = sum(w[i] * chunks[i][3 - i] for i in range(4)) / w.sum()
    np.testing.assert_allclose(actions[3], np.clip(expected, -1, 1), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(actions[0], np.clip(chunks[0][0], -1, 1), rtol=1e-6)
    policy.reset()  # a new episode forgets the old chunks
    assert policy.act(observations[0]) == pytest.approx(np.clip(chunks[-1][0], -1, 1))


def test_open_loop_chunks_without_ensembling(spec, make_batch, obs_sequence):
    policy = tiny_policy(spec, temporal_ensemble=False)
    observations = obs_sequence(make_batch(policy.config), 12)
    policy.reset()
    for obs in observations:
        assert policy.act(obs).shape == (7,)
    assert policy.n_chunks == math.ceil(12 / policy.config.seq_length)


def test_config_errors():
    family = get_family("act")
    with pytest.raises(VantageError, match="bogus"):
        family.config("cpu", {"bogus": 1})
    with pytest.raises(VantageError, match="frame_stack"):
        family.config("cpu", {"frame_stack": 2})


def test_presets():
    family = get_family("act")
    paper = family.config("paper")
    assert (paper.hidden_dim, paper.n_encoder_layers, paper.n_decoder_layers) == (512, 4, 7)
    assert (paper.seq_length, paper.kl_weight, paper.encoder) == (100, 10.0, "resnet18_gn")
    assert family.config("cpu").encoder == "small_conv"
    assert family.config("cpu").ensemble_m == 0.01


def test_paper_preset_computes_a_loss(spec, make_batch):
    """ResNet-18 GN + the paper's transformer build and run on real observations (no training)."""
    config = get_family("act").config("paper")
    policy = ACTPolicy(config, spec)
    assert np.isfinite(policy.loss(make_batch(config, batch_size=2)))


def test_acting_after_a_training_step_runs_the_model_in_eval_mode(spec, make_batch, obs_sequence):
    policy = tiny_policy(spec)
    batch = make_batch(policy.config)
    policy.train_step(batch)
    assert policy.model.training
    policy.reset()
    policy.act(obs_sequence(batch, 1)[0])
    assert not any(module.training for module in policy.model.modules())
