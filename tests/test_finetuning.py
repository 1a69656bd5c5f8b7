"""Fine-tuning from π0: exact start, the preset's settings applied, π0's optimizer state and
normalization carried, D0's share of the batches, and the forgetting check."""

import math

import numpy as np
import pytest
import torch
from torch.utils.data import ConcatDataset, TensorDataset

from vantage.errors import VantageError
from vantage.policies import get_family
from vantage.policies.base import FinetuneSettings
from vantage.policies.batches import batch_loader
from vantage.training import OPTIMIZER, load_policy, sampling_weights, train, weights_digest
from vantage.training.finetune import finetune, forgetting_warning, learning_rate_schedule

TINY = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "steps": 4, "crop": None}


@pytest.fixture(scope="module")
def pi0(lift_default, tmp_path_factory):
    return train("bc", "cpu", [lift_default], tmp_path_factory.mktemp("runs") / "bc0", overrides=TINY, progress=False)


def _tensors(checkpoint) -> dict[str, torch.Tensor]:
    policy, _ = load_policy(checkpoint.path)
    return dict(policy.state_dict()["robomimic"])  # robomimic's nets.state_dict()


def _largest_change(a, b) -> float:
    ta, tb = _tensors(a), _tensors(b)
    return max(float((ta[k] - tb[k]).abs().max()) for k in ta)


def test_finetune_starts_from_exactly_pi0_and_never_from_a_finetune(pi0, lift_default, lift_view, tmp_path):
    tuned = finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 3}, progress=False)
    assert tuned.meta["initial_weights_sha256"] == pi0.meta["weights_sha256"]
    base_policy, _ = load_policy(pi0.path)
    assert weights_digest(base_policy) == pi0.meta["weights_sha256"]
    assert tuned.meta["weights_sha256"] != pi0.meta["weights_sha256"]  # it did train
    assert tuned.meta["base"]["key"] == pi0.key and tuned.meta["samples"] > pi0.meta["samples"]
    assert tuned.meta["finetune"]["steps"] == 3 and tuned.meta["steps"] == 3
    assert not (tuned.path / OPTIMIZER).exists()  # only π0 carries optimizer state
    again = finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 3}, progress=False)
    assert again.reused
    with pytest.raises(VantageError, match="never from an earlier fine-tune"):
        finetune(tuned.path, [lift_default], tmp_path / "ft2", overrides={"steps": 1}, progress=False)


def test_the_presets_finetune_settings_are_the_ones_applied(pi0, lift_default, lift_view, tmp_path, monkeypatch):
    """With the preset's learning rate at 1e-9, the weights hardly move; at π0's rate (1e-3) they do."""
    data = [lift_default, lift_view]
    family = get_family("bc")
    monkeypatch.setitem(family.finetune_presets, "cpu", {"learning_rate": 1e-9, "steps": 3})
    assert family.finetune_settings("cpu").learning_rate == 1e-9
    still = finetune(pi0.path, data, tmp_path / "still", progress=False)
    assert still.meta["learning_rate"] == 1e-9 and still.meta["finetune"]["steps"] == 3
    assert _largest_change(still, pi0) < 1e-7
    moved = finetune(pi0.path, data, tmp_path / "moved", overrides={"learning_rate": 1e-3}, progress=False)
    assert moved.meta["finetune"]["warmup_steps"] == 0  # the (patched) preset's, not the real one's 100
    assert _largest_change(moved, pi0) > 1e-3  # three Adam steps of ~1e-3 each
    assert moved.key != still.key  # the settings are part of the fine-tune's key


def test_fresh_adam_first_step_is_the_full_rate_pi0_moments_are_not(pi0, lift_default, tmp_path):
    """A fresh Adam's first update is lr·sign(g) on every weight; π0's saved moments give a scaled step."""

    def first_step_sizes(optimizer_state: str) -> np.ndarray:
        overrides = {"learning_rate": 1e-3, "warmup_steps": 0, "steps": 1, "optimizer_state": optimizer_state}
        tuned = finetune(pi0.path, [lift_default], tmp_path / optimizer_state, overrides=overrides, progress=False)
        ta, tb = _tensors(tuned), _tensors(pi0)
        deltas = torch.cat([(ta[k] - tb[k]).abs().flatten() for k in ta if ta[k].is_floating_point()])
        return deltas[deltas > 0].numpy()

    fresh, carried = first_step_sizes("fresh"), first_step_sizes("base")
    assert np.median(fresh) == pytest.approx(1e-3, rel=0.02)
    assert abs(np.median(carried) - 1e-3) > 1e-4


def test_a_pi0_without_optimizer_state_is_refused_for_carried_moments(pi0, lift_default, tmp_path):
    import shutil

    old = tmp_path / "old_pi0"
    shutil.copytree(pi0.path, old)
    (old / OPTIMIZER).unlink()
    with pytest.raises(VantageError, match="optimizer_state to fresh"):
        overrides = {"steps": 1, "optimizer_state": "base"}
        finetune(old, [lift_default], tmp_path / "ft", overrides=overrides, progress=False)


def test_finetune_keeps_pi0s_normalization(lift_default, lift_view, tmp_path):
    """Diffusion Policy's low-dim statistics are π0's after a fine-tune (frozen, never refit on D0 ∪ Dθ)."""
    tiny = {"steps": 10, "batch_size": 4, "down_dims": (16, 32), "conv_channels": 8, "image_feature_dim": 16}
    base = train("diffusion", "cpu", [lift_default], tmp_path / "dp0", overrides=tiny, progress=False)
    tuned = finetune(base.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 3}, progress=False)
    a, _ = load_policy(base.path)
    b, _ = load_policy(tuned.path)
    stats_a, stats_b = a.ema_model.obs_encoder.low_dim, b.ema_model.obs_encoder.low_dim
    for name in ("mean", "m2", "count"):
        assert torch.equal(getattr(stats_a, name), getattr(stats_b, name))
    assert _changed(a.model, b.model)  # the weights did train


def _changed(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    return any(not torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters(), strict=True))


def test_learning_rate_schedule():
    warm = learning_rate_schedule(FinetuneSettings(warmup_steps=4, schedule="constant"), 1e-3)
    assert [warm(s, 10) for s in range(5)] == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3])
    cosine = learning_rate_schedule(FinetuneSettings(warmup_steps=2, schedule="cosine"), 1e-3)
    assert cosine(2, 12) == pytest.approx(1e-3)
    assert cosine(7, 12) == pytest.approx(5e-4)
    assert cosine(11, 12) < cosine(10, 12) < cosine(7, 12)
    assert cosine(11, 12) == pytest.approx(1e-3 * 0.5 * (1 + math.cos(math.pi * 0.9)))


def test_base_fraction_sets_d0s_share_of_the_batches():
    d0, other = TensorDataset(torch.zeros(100)), TensorDataset(torch.ones(300))
    data = ConcatDataset([d0, other])
    weights = sampling_weights([100, 300], 0.5)
    assert float(weights[:100].sum()) == pytest.approx(0.5) and float(weights.sum()) == pytest.approx(1.0)
    drawn = torch.cat([b[0] for b in batch_loader(data, 50, seed=0, weights=weights)])
    assert len(drawn) == 400 and 0.42 < float((drawn == 0).float().mean()) < 0.58  # by size it would be 0.25
    again = torch.cat([b[0] for b in batch_loader(data, 50, seed=0, weights=weights)])
    assert torch.equal(drawn, again)


def test_forgetting_check_flags_a_broken_finetune_and_passes_a_gentle_one(pi0, lift_default, lift_view, tmp_path):
    data = [lift_default, lift_view]
    overrides = {"steps": 3, "learning_rate": 1e-6}
    gentle = finetune(pi0.path, data, tmp_path / "gentle", overrides=overrides, progress=False)
    check = gentle.meta["d0_loss"]
    assert check["ratio"] == pytest.approx(1.0, abs=0.05) and not check["forgetting"]
    assert forgetting_warning(gentle) is None
    overrides = {"steps": 3, "learning_rate": 1.0, "warmup_steps": 0}
    broken = finetune(pi0.path, data, tmp_path / "broken", overrides=overrides, progress=False)
    assert broken.meta["d0_loss"]["forgetting"] and broken.meta["d0_loss"]["ratio"] > 1.5
    warning = forgetting_warning(broken)
    assert warning is not None and "\n" not in warning and "learning_rate" in warning


def test_bad_settings_are_one_line_errors(pi0, lift_default, tmp_path):
    with pytest.raises(VantageError, match=r"bc fine-tune: unknown key 'lerning_rate': remove it or fix its spelling"):
        finetune(pi0.path, [lift_default], tmp_path / "x", overrides={"lerning_rate": 1e-4}, progress=False)
    with pytest.raises(VantageError, match=r"bc fine-tune: base_fraction"):
        finetune(pi0.path, [lift_default], tmp_path / "x", overrides={"base_fraction": 2}, progress=False)
    assert not (tmp_path / "x").exists()


def test_forgetting_check_uses_d0s_held_out_demos_when_it_has_them(pi0, lift_default, tmp_path):
    import shutil

    import h5py

    from vantage.data.hdf5 import write_masks
    from vantage.training.finetune import d0_loss, held_out_split

    assert held_out_split(lift_default) == "train"  # 3 demos: no valid split
    split = tmp_path / "d0_split.hdf5"
    shutil.copy(lift_default, split)
    with h5py.File(split, "a") as f:
        del f["mask"]
        write_masks(f, {"train": ["demo_0", "demo_1"], "valid": ["demo_2"]})
    assert held_out_split(split) == "valid"
    policy, _ = load_policy(pi0.path)
    assert d0_loss(policy, split, "valid") != d0_loss(policy, split, "train")
    tuned = finetune(pi0.path, [split], tmp_path / "ft", overrides={"steps": 2}, progress=False)
    assert tuned.meta["d0_loss"]["split"] == "valid"
    assert tuned.meta["d0_loss"]["base"] == pytest.approx(d0_loss(policy, split, "valid"))
    tuned_policy, _ = load_policy(tuned.path)  # the kept batches were not changed by scoring π0 on them
    assert tuned.meta["d0_loss"]["finetune"] == pytest.approx(d0_loss(tuned_policy, split, "valid"))
