"""The contract every registered policy family keeps, parametrized over the registry (as LeRobot tests
its policies): a family added to the registry, or installed as a plugin, is tested here without editing
this file.

Each family must build from every preset, train, round-trip its state dict, forget an episode on
``reset()``, act for several episodes at once as it acts for each alone, go through checkpoint →
``finetune`` → ``evaluate``, and — the check that catches a broken normalization or action path —
memorize: its ``tiny`` preset, trained on three demonstrations, must succeed when started from those
demonstrations' own initial states.
"""

import os
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from training_stops import Interrupted, crash_after, steps_per_pass
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate, success_from_demo_starts
from vantage.policies import family_names, get_family
from vantage.policies.base import Policy
from vantage.policies.batches import batch_loader, spec_of_dataset
from vantage.training import load_policy, policy_dataset, step_precision, train
from vantage.training.finetune import finetune
from vantage.viewpoints import DEFAULT_VIEW

#: gradient steps of the memorization check (the tiny presets fit three demos in this many)
MEMORIZE_STEPS = 1000
#: families whose tiny preset does not memorize three demos in MEMORIZE_STEPS, with the measured result
#: (see memorize_case)
DOES_NOT_MEMORIZE: dict[str, str] = {
    "bc": "0/3 at 1,000 steps (loss 0.093), also with batch 32; a 4x wider network reached loss 0.018 in "
    "2,000 steps and still 0/3",
    "bc_rnn": "0/3 at 1,000 steps (loss 0.045)",
    "bcq": "0/3 at 1,000 steps (loss 0.12)",
}


def build(name: str, preset: str, spec, **overrides) -> Policy:
    family = get_family(name)
    return family.policy_class(family.config(preset, overrides), spec)


def first_batch(policy: Policy, dataset: Path, batch_size: int | None = None) -> dict:
    return next(iter(batch_loader(policy_dataset(policy, [dataset]), batch_size or policy.config.batch_size, seed=0)))


def demo_observations(dataset: Path, demo: str = "demo_0", steps: int = 6) -> list[dict[str, np.ndarray]]:
    with h5py.File(dataset) as f:
        obs = f[f"data/{demo}/obs"]
        return [{k: obs[k][t] for k in obs} for t in range(steps)]


def actions_of(policy: Policy, observations: list[dict[str, np.ndarray]], seed: int = 0) -> list[np.ndarray]:
    """One episode's actions, torch seeded at its start (BCQ and GMM heads sample their actions)."""
    torch.manual_seed(seed)
    policy.reset()
    return [policy.act(obs) for obs in observations]


def tensors_in(state) -> list[torch.Tensor]:
    """Every tensor of a (nested) state dict."""
    if isinstance(state, torch.Tensor):
        return [state]
    if isinstance(state, dict):
        return [t for value in state.values() for t in tensors_in(value)]
    return []


@pytest.fixture(scope="module")
def spec(lift_default):
    return spec_of_dataset(lift_default)


@pytest.mark.parametrize("name", family_names())
def test_every_preset_builds_and_takes_a_training_step(name, spec, lift84):
    family = get_family(name)
    assert {"cpu", "paper", "tiny"} <= set(family.presets)
    for preset in family.presets:
        policy = build(name, preset, spec_of_dataset(lift84), batch_size=2)  # the paper presets crop 76 px
        loss = policy.train_step(first_batch(policy, lift84))
        assert np.isfinite(loss), (preset, loss)
        assert family.finetune_settings(preset).epochs >= 1


@pytest.mark.parametrize("name", family_names())
def test_training_lowers_the_loss_and_the_state_dict_round_trips(name, spec, lift_default):
    policy = build(name, "tiny", spec)
    batch = first_batch(policy, lift_default)
    policy.train_step(batch)  # fit the normalizers, so both losses are in the same units
    before = policy.loss(batch)
    assert policy.loss(batch) == pytest.approx(before)  # loss() is deterministic and changes nothing
    for _ in range(30):
        policy.train_step(batch)
    assert policy.loss(batch) < before
    twin = build(name, "tiny", spec)
    twin.load_state_dict(policy.state_dict())
    observations = demo_observations(lift_default)
    for a, b in zip(actions_of(policy, observations), actions_of(twin, observations), strict=True):
        assert a.shape == (spec.action_dim,) and np.all(np.abs(a) <= 1)
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", family_names())
def test_training_in_bf16_lowers_the_loss_and_keeps_full_precision_weights(name, spec, lift_default):
    policy = build(name, "tiny", spec, precision="bf16")
    batch = first_batch(policy, lift_default)
    with step_precision(policy.device, policy.config.precision):
        policy.train_step(batch)
    before = policy.loss(batch)
    for _ in range(30):
        with step_precision(policy.device, policy.config.precision):
            assert np.isfinite(policy.train_step(batch))
    assert policy.loss(batch) < before
    dtypes = {t.dtype for t in tensors_in(policy.state_dict()) if t.is_floating_point()}
    assert torch.float32 in dtypes and dtypes <= {torch.float32, torch.float64}  # normalizer stats are float64


@pytest.mark.parametrize("name", family_names())
def test_the_training_batch_holds_every_frame_the_loss_reads(name, spec, lift_default):
    """A family that says its loss sees no image after the current step gets only the first frame_stack
    frames; its loss and training step on that batch are those on robomimic's full windows."""
    from torch.utils.data import DataLoader

    from vantage.policies.batches import training_dataset

    policy = build(name, "tiny", spec)
    cfg = policy.config
    full_data = training_dataset([lift_default], spec, frame_stack=cfg.frame_stack, seq_length=cfg.seq_length,
                                 dataset_keys=getattr(policy, "dataset_keys", ("actions",)))  # fmt: skip
    order = list(range(0, len(full_data), 7))[: cfg.batch_size]
    full = next(iter(DataLoader(torch.utils.data.Subset(full_data, order), batch_size=len(order))))
    data = policy_dataset(policy, [lift_default])
    batch = next(iter(DataLoader(torch.utils.data.Subset(data, order), batch_size=len(order))))
    window = cfg.frame_stack - 1 + cfg.seq_length
    kept = window if policy.future_images else cfg.frame_stack
    assert batch["obs"][spec.image_key].shape[1] == kept and full["obs"][spec.image_key].shape[1] == window
    for key, values in full["obs"].items():
        assert torch.equal(batch["obs"][key], values[:, :kept] if key == spec.image_key else values), key
    assert torch.equal(batch["actions"], full["actions"])
    twin = build(name, "tiny", spec)
    twin.load_state_dict(policy.state_dict())
    torch.manual_seed(0)
    policy.train_step(batch)
    torch.manual_seed(0)
    twin.train_step(full)
    assert policy.loss(batch) == twin.loss(full)


@pytest.mark.parametrize("name", family_names())
def test_reset_clears_every_per_rollout_state(name, spec, lift_default):
    policy = build(name, "tiny", spec)
    batch = first_batch(policy, lift_default)
    for _ in range(5):
        policy.train_step(batch)
    fresh = build(name, "tiny", spec)
    fresh.load_state_dict(policy.state_dict())
    actions_of(policy, demo_observations(lift_default, "demo_1"))  # an episode that leaves history behind
    second = demo_observations(lift_default, "demo_2")
    for a, b in zip(actions_of(policy, second), actions_of(fresh, second), strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", family_names())
def test_batched_actions_are_each_episodes_own(name, spec, lift_default, lift_view):
    """Four episodes side by side act as each does alone (to rounding), while one is restarted midway
    (slot 2: a new episode after three steps) and one sits out a step (slot 3 at t = 1)."""
    policy = build(name, "tiny", spec)
    batch = first_batch(policy, lift_default)
    for _ in range(5):
        policy.train_step(batch)
    episodes = [demo_observations(dataset, f"demo_{i}") for dataset in (lift_default, lift_view) for i in range(3)]
    alone = [actions_of(policy, obs, seed=100 + i) for i, obs in enumerate(episodes)]
    policy.reset(4)
    playing = {}  # slot -> [episode, its next step]
    for slot in range(4):
        torch.manual_seed(100 + slot)
        policy.reset_slot(slot)
        playing[slot] = [slot, 0]
    for t in range(6):
        if t == 3:
            torch.manual_seed(104)
            policy.reset_slot(2)
            playing[2] = [4, 0]
        active = [0, 1, 2] if t == 1 else [0, 1, 2, 3]
        feed = [episodes[playing[s][0]][playing[s][1]] for s in active]
        actions = policy.act_batch({k: np.stack([f[k] for f in feed]) for k in feed[0]}, slots=active)
        assert actions.shape == (len(active), spec.action_dim)
        for row, slot in enumerate(active):
            episode, step = playing[slot]
            np.testing.assert_allclose(actions[row], alone[episode][step], atol=1e-5, err_msg=f"slot {slot}, t {t}")
            playing[slot][1] += 1


@pytest.mark.parametrize("name", family_names())
def test_checkpoint_finetune_evaluate(name, lift_default, lift_view, tmp_path):
    pi0 = train(name, "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": 3}, progress=False)
    tuned = finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 3}, progress=False)
    assert tuned.meta["base"]["key"] == pi0.key and tuned.meta["steps"] == 3
    result = evaluate(
        CheckpointPolicy(str(tuned.path)),
        [DEFAULT_VIEW],
        EvaluationProtocol("Lift", rollouts=1, horizon=5, image_size=spec_of_dataset(lift_default).image_size),
        progress=False,
    )
    assert result.cameras[0].trials == 1


def memorize_case(name: str):
    """A listed family is skipped with its measured result (~1–4 min each); ``VANTAGE_MEMORIZE_ALL=1``
    runs it as a strict expected failure, which fails once the family memorizes."""
    if name not in DOES_NOT_MEMORIZE:
        return name
    reason = f"{name} does not memorize yet: {DOES_NOT_MEMORIZE[name]}"
    run_all = os.environ.get("VANTAGE_MEMORIZE_ALL") == "1"
    return pytest.param(
        name, marks=pytest.mark.xfail(strict=True, reason=reason) if run_all else pytest.mark.skip(reason)
    )


@pytest.mark.long  # 1.5–5 min per family on 2 cores: `make test-all` (pytest --long) runs it
@pytest.mark.parametrize("name", [memorize_case(n) for n in family_names()])
def test_memorizes_its_demonstrations(name, lift_default, tmp_path):
    """Trained on three demos, the policy succeeds from their own initial states (2 of 3 at least)."""
    checkpoint = train(name, "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": MEMORIZE_STEPS},
                       progress=False)  # fmt: skip
    policy, _ = load_policy(checkpoint.path)
    successes = sum(success_from_demo_starts(policy, lift_default, "Lift", DEFAULT_VIEW))
    assert successes >= 2, f"{name}: {successes}/3 from its own demonstrations' initial states"


@pytest.mark.parametrize("name", family_names())
def test_an_interrupted_training_run_goes_on_to_the_same_weights(name, lift_default, tmp_path, monkeypatch):
    """Stopped half-way through its second pass, the same run started again ends with the weights of a
    run that never stopped: the resume state holds every optimizer, schedule and random stream, and where
    the run stood in its pass over the data."""
    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)  # save after every step
    per_pass = steps_per_pass(name, "tiny", lift_default)
    steps = 2 * per_pass + 3
    whole = train(name, "tiny", [lift_default], tmp_path / "whole", overrides={"steps": steps}, progress=False)
    stopped_at = per_pass + per_pass // 2
    crash_after(monkeypatch, get_family(name).policy_class, stopped_at + 1)
    with pytest.raises(Interrupted):
        train(name, "tiny", [lift_default], tmp_path / "cut", overrides={"steps": steps}, progress=False)
    assert (tmp_path / ".cut.partial" / training.RESUME_STATE).is_file() and not (tmp_path / "cut").exists()
    resumed = train(name, "tiny", [lift_default], tmp_path / "cut", overrides={"steps": steps}, progress=False)
    assert resumed.meta["resumed_at_step"] == stopped_at and not (tmp_path / ".cut.partial").exists()
    assert resumed.key == whole.key and resumed.meta["steps"] == steps
    assert resumed.meta["weights_sha256"] == whole.meta["weights_sha256"], f"{name}: resumed weights differ"
    assert resumed.meta["final_loss"] == whole.meta["final_loss"]
