"""What a trained policy acts on: the actions' move when its image (or camera) is another frame's; a dead
image encoder shows as 0, is recorded with the checkpoint, warned of, and fails ``vantage checkpoint check``."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from vantage.cameras import CAMERA_KEY
from vantage.cli.main import main as cli_main
from vantage.data.merge import merge_datasets
from vantage.errors import VantageError
from vantage.training import load_policy, train
from vantage.training.checkpoints import write_checkpoint
from vantage.training.reliance import dataset_frames, image_blind_warning, input_reliance, reliance_of


def killed_image_encoder(policy) -> None:
    """Every unit of a BC's image encoder dead, as training can leave it: its last convolution's output a
    constant (weights and bias at zero), so the spatial softmax's keypoints no longer move with the image."""
    encoder = policy.algo.nets["policy"].nets["encoder"].nets["obs"].obs_nets[policy.spec.image_key]
    last = [m for m in encoder.backbone.modules() if isinstance(m, torch.nn.Conv2d)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()


@pytest.fixture(scope="module")
def tiny_bc(lift_view, tmp_path_factory):
    return train("bc", "tiny", [lift_view], tmp_path_factory.mktemp("bc") / "pi0", overrides={"steps": 3},
                 progress=False)  # fmt: skip


def test_a_trained_policy_relies_on_its_image_and_a_dead_encoder_on_nothing(tiny_bc, lift_view):
    policy, _ = load_policy(tiny_bc.path)
    frames = dataset_frames(policy, lift_view, 16, seed=3)
    assert frames[policy.spec.image_key].shape[0] == 16
    assert set(frames) == set(policy.spec.obs_keys)
    alive = input_reliance(policy, frames, policy.spec.image_key)
    assert alive.ratio > 1e-3 and not alive.ignored
    state = input_reliance(policy, frames, "robot0_eef_pos")
    assert state.shift > 0  # the robot's state moves the action too
    killed_image_encoder(policy)
    dead = input_reliance(policy, frames, policy.spec.image_key)
    assert dead.ratio == 0.0 and dead.ignored and dead.spread > 0  # it still acts, on the state alone


def test_the_frames_are_seeded_and_bad_requests_are_one_line(tiny_bc, lift_view):
    policy, _ = load_policy(tiny_bc.path)
    a, b = (dataset_frames(policy, lift_view, 8, seed=1) for _ in range(2))
    assert all((a[k] == b[k]).all() for k in a)
    with pytest.raises(VantageError, match="at least 2") as err:
        dataset_frames(policy, lift_view, 1)
    assert "\n" not in str(err.value)
    with pytest.raises(VantageError, match="reads no 'nothing'"):
        input_reliance(policy, a, "nothing")


def test_training_records_the_reliance_and_warns_of_a_dead_encoder(tiny_bc, tmp_path, capsys):
    assert tiny_bc.meta["reliance"]["agentview_image"]["ratio"] > 1e-3
    assert image_blind_warning(tiny_bc) is None
    dead_meta = {**tiny_bc.meta, "reliance": {"agentview_image": {**tiny_bc.meta["reliance"]["agentview_image"],
                                                                   "ratio": 0.0}}}  # fmt: skip
    warning = image_blind_warning(dataclasses.replace(tiny_bc, meta=dead_meta))
    assert warning and "image encoder is dead" in warning and "\n" not in warning
    older = {k: v for k, v in tiny_bc.meta.items() if k != "reliance"}  # written before it was measured
    assert image_blind_warning(dataclasses.replace(tiny_bc, meta=older)) is None


def test_measuring_leaves_torch_random_state_as_it_was(tiny_bc, lift_view):
    from vantage.training.reliance import reliance_record

    policy, _ = load_policy(tiny_bc.path)
    torch.manual_seed(7)
    expected = torch.rand(3)
    torch.manual_seed(7)
    reliance_record(policy, lift_view)
    assert torch.equal(torch.rand(3), expected)


def test_checkpoint_check_exits_1_for_a_dead_encoder(tiny_bc, lift_view, tmp_path, capsys):
    assert cli_main(["checkpoint", "check", str(tiny_bc.path), "--data", str(lift_view), "--frames", "8"]) == 0
    assert "agentview_image" in capsys.readouterr().out
    policy, _ = load_policy(tiny_bc.path)
    killed_image_encoder(policy)
    dead = write_checkpoint(tmp_path / "dead", policy, {k: v for k, v in tiny_bc.meta.items() if "sha256" not in k})
    assert cli_main(["checkpoint", "check", str(dead.path), "--data", str(lift_view), "--frames", "8"]) == 1
    out = capsys.readouterr().out
    assert "(ignored)" in out and "image encoder is dead" in out


def test_a_camera_aware_policy_is_checked_on_its_camera_where_the_frames_have_several(lift_default, lift_view,
                                                                                    tmp_path):  # fmt: skip
    aware = train("bc", "tiny", [lift_view], tmp_path / "aware", overrides={"steps": 3, "camera": "plucker"},
                  progress=False)  # fmt: skip
    policy, _ = load_policy(aware.path)
    one_view = [r.key for r in reliance_of(policy, lift_view, 8)]
    assert one_view == ["agentview_image"]  # one camera: swapping it for itself would say nothing
    both = merge_datasets([lift_default, lift_view], tmp_path / "both.hdf5")
    measured = {r.key: r for r in reliance_of(policy, both, 16)}
    assert set(measured) == {"agentview_image", CAMERA_KEY}
    assert measured[CAMERA_KEY].shift > 0  # the ray map moves a camera-aware policy's action


def test_checkpoint_check_refuses_a_missing_or_corrupt_file_in_one_line(tiny_bc, tmp_path, capsys):
    junk = tmp_path / "junk.hdf5"
    junk.write_text("not hdf5")
    for data in (tmp_path / "absent.hdf5", junk):
        assert cli_main(["checkpoint", "check", str(tiny_bc.path), "--data", str(data)]) == 2
        err = capsys.readouterr().err
        assert str(data) in err and err.count("\n") == 1
