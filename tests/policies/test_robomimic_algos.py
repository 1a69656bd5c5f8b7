"""BC, BC-RNN, BC-Transformer and BCQ through robomimic: they learn, save, reload and act."""

import numpy as np
import pytest
import torch

from vantage.errors import VantageError
from vantage.policies import BUILT_IN_FAMILIES, get_family
from vantage.policies.batches import batch_loader, spec_of_dataset, training_dataset


def make(name: str, dataset):
    torch.manual_seed(0)
    family = get_family(name)
    config = family.config("tiny")
    spec = spec_of_dataset(dataset)
    policy = family.policy_class(config, spec)
    data = training_dataset(
        [dataset], spec, frame_stack=config.frame_stack, seq_length=config.seq_length, dataset_keys=policy.dataset_keys
    )
    batch = next(iter(batch_loader(data, config.batch_size, seed=0)))
    return family, policy, batch


def observations(batch, policy, steps: int = 4):
    """A short sequence of single-step observations taken from a batch."""
    t = policy.config.frame_stack - 1
    return [{k: v[i, t].numpy() for k, v in batch["obs"].items()} for i in range(steps)]


@pytest.mark.parametrize("name", ["bc", "bc_rnn", "bc_transformer", "bcq"])
def test_loss_goes_down_on_a_fixed_batch(name, lift_default):
    _, policy, batch = make(name, lift_default)
    before = policy.loss(batch)
    assert policy.loss(batch) == pytest.approx(before)  # loss() is deterministic and changes nothing
    for _ in range(50):
        policy.train_step(batch)
    after = policy.loss(batch)
    assert after < 0.9 * before, (before, after)


@pytest.mark.parametrize("name", ["bc", "bc_rnn", "bc_transformer", "bcq"])
def test_state_dict_round_trip_gives_identical_actions(name, lift_default):
    family, policy, batch = make(name, lift_default)
    for _ in range(3):
        policy.train_step(batch)
    twin = family.policy_class(policy.config, policy.spec)
    twin.load_state_dict(policy.state_dict())
    obs = observations(batch, policy)
    for actor in (policy, twin):
        torch.manual_seed(0)  # BCQ samples candidate actions: both episodes start from the same stream
        actor.reset()
    for ob in obs:
        a, b = policy.act(ob), twin.act(ob)
        assert a.shape == (7,) and np.all(np.abs(a) <= 1.0)
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", ["bc", "bc_rnn", "bcq"])
def test_acts_as_robomimics_own_rollout_policy(name, lift_default):
    """Our per-slot acting gives the actions robomimic's ``RolloutPolicy`` gives for one episode
    (BC-RNN over more steps than its horizon, so its hidden-state restart is compared too)."""
    from robomimic.algo import RolloutPolicy

    _, policy, batch = make(name, lift_default)
    for _ in range(3):
        policy.train_step(batch)
    obs = observations(batch, policy, steps=policy.config.seq_length + 3)
    torch.manual_seed(7)
    policy.reset()
    ours = [policy.act(ob) for ob in obs]
    rollout = RolloutPolicy(policy.algo)  # takes one processed observation, as robomimic's env wrappers give
    processed = [{k: v[0].numpy() for k, v in policy._processed({k: v[None] for k, v in ob.items()}).items()}
                 for ob in obs]  # fmt: skip
    torch.manual_seed(7)
    rollout.start_episode()
    theirs = [np.clip(rollout(ob=ob), -1, 1) for ob in processed]
    for a, b in zip(ours, theirs, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_bc_transformer_keeps_its_own_frame_stack(lift_default):
    _, policy, batch = make("bc_transformer", lift_default)
    obs = observations(batch, policy, steps=3)
    policy.reset()
    first = [policy.act(ob) for ob in obs]
    policy.reset()  # a reset forgets the history: the same sequence gives the same actions again
    assert all(np.array_equal(a, b) for a, b in zip(first, [policy.act(ob) for ob in obs], strict=True))
    assert len(policy._slots[0].history) == policy.config.frame_stack


def test_configs_are_locked_and_presets_named():
    family = get_family("bc")
    with pytest.raises(VantageError, match="actor_layerz"):
        family.config("cpu", {"actor_layerz": (8,)})
    with pytest.raises(VantageError, match="unknown preset"):
        family.config("gpu")
    with pytest.raises(VantageError, match="seq_length"):
        get_family("bcq").config("cpu", {"seq_length": 3})
    with pytest.raises(VantageError, match="unknown policy family"):
        get_family("gail")
    for name in BUILT_IN_FAMILIES:
        assert {"cpu", "paper"} <= set(get_family(name).presets)
    paper = get_family("bc").config("paper")
    assert paper.encoder == "resnet18" and paper.crop == 76 and paper.batch_size == 16


def test_a_crop_larger_than_the_images_is_refused(lift_default):
    family = get_family("bc")
    spec = spec_of_dataset(lift_default)  # 48 px images
    with pytest.raises(VantageError, match="crop 76 px does not fit 48 px"):
        family.policy_class(family.config("cpu"), spec)


@pytest.mark.parametrize("samples", [3, 10])
def test_bcq_scores_as_many_candidate_actions_as_its_config_asks(samples, lift_default):
    """``rollout_samples`` is the number of VAE proposals the critic ranks at each control step."""
    family = get_family("bcq")
    config = family.config("tiny", {"rollout_samples": samples})
    policy = family.policy_class(config, spec_of_dataset(lift_default))
    assert policy.algo.algo_config.critic.num_action_samples_rollout == samples
    seen = []
    critic = policy.algo.nets["critic"][0]
    handle = critic.register_forward_hook(lambda _m, inputs, _o: seen.append(len(inputs[1])))
    try:
        _, _, batch = make("bcq", lift_default)
        policy.reset()
        policy.act(observations(batch, policy, steps=1)[0])
    finally:
        handle.remove()
    assert seen == [samples]


@pytest.mark.parametrize("name", ["bc", "bc_rnn"])
def test_acting_after_a_training_step_runs_the_networks_in_eval_mode(name, lift_default):
    _, policy, batch = make(name, lift_default)
    policy.train_step(batch)
    assert policy.algo.nets.training
    policy.reset()
    policy.act(observations(batch, policy, 1)[0])
    assert not any(module.training for module in policy.algo.nets.modules())
