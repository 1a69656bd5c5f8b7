"""Pretraining π0, content-addressed checkpoints, and the train / finetune CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.finetuning import finetune
from vantage.training import OPTIMIZER, TENSORBOARD, load_policy, read_checkpoint, train

TINY = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "steps": 4, "crop": None}


@pytest.fixture(scope="module")
def pi0(lift_default, tmp_path_factory):
    return train("bc", "cpu", [lift_default], tmp_path_factory.mktemp("runs") / "bc0", overrides=TINY, progress=False)


def test_checkpoint_records_what_produced_it(pi0, lift_default):
    meta = json.loads((pi0.path / "policy.json").read_text())
    assert meta["family"] == "bc" and meta["preset"] == "cpu" and meta["seed"] == 0 and meta["base"] is None
    assert meta["datasets"][0]["name"] == lift_default.name and len(meta["datasets"][0]["sha256"]) == 64
    assert meta["steps"] == 4 and meta["spec"]["image_size"] == 48


def test_reloaded_policy_acts_identically(pi0, lift_default):
    import h5py

    a, _ = load_policy(pi0.path)
    b, _ = load_policy(pi0.path)
    with h5py.File(lift_default) as f:
        demo = f["data/demo_0/obs"]
        obs = [{k: demo[k][t] for k in demo} for t in range(5)]
    a.reset()
    b.reset()
    for ob in obs:
        assert np.array_equal(a.act(ob), b.act(ob))


def test_a_repeated_run_is_found_not_recomputed(pi0, lift_default):
    before = (pi0.path / "weights.pt").stat().st_mtime_ns
    again = train("bc", "cpu", [lift_default], pi0.path, overrides=TINY, progress=False)
    assert again.reused and again.key == pi0.key
    assert (pi0.path / "weights.pt").stat().st_mtime_ns == before
    with pytest.raises(VantageError, match="holds another run"):
        train("bc", "cpu", [lift_default], pi0.path, overrides={**TINY, "steps": 5}, seed=1, progress=False)


def test_a_checkpoint_of_other_policy_inputs_is_not_reused(pi0, lift_default, monkeypatch):
    """Same family, config, data and seed, but the policy would read other observations (code that derives
    the spec changed, say): the checkpoint's key covers its inputs, so it is refused, not fine-tuned on."""
    import dataclasses

    import vantage.training as training

    derived = training.spec_of_dataset(lift_default)
    other = dataclasses.replace(derived, low_dim=(*derived.low_dim, ("object", 10)))
    monkeypatch.setattr(training, "spec_of_dataset", lambda path: other)
    with pytest.raises(VantageError, match="holds another run"):
        train("bc", "cpu", [lift_default], pi0.path, overrides=TINY, progress=False)


def test_pi0_checkpoint_carries_its_optimizer_state(pi0):
    import torch

    policy, _ = load_policy(pi0.path)
    states = torch.load(pi0.path / OPTIMIZER, weights_only=False)
    assert len(states) == len(policy.optimizers()) == 1
    moments = next(iter(states[0]["state"].values()))
    assert moments["exp_avg"].abs().sum() > 0 and int(moments["step"]) == 4  # Adam's m after π0's 4 steps


def read_curves(folder):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(folder))
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in events.Tags()["scalars"]}


def test_training_curves_are_written_next_to_the_checkpoint(pi0, lift_default, lift_view, tmp_path):
    curves = read_curves(pi0.path / TENSORBOARD)
    assert [step for step, _ in curves["loss/total"]] == [0, 1, 2, 3]
    assert curves["loss/total"][0][1] == pytest.approx(pi0.meta["first_loss"])
    assert {"learning_rate", "loss/total"} <= set(curves)
    assert not [p for p in pi0.path.parent.iterdir() if ".curves." in p.name]  # the temporary folder moved in
    tuned = finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 20, "warmup_steps": 10},
                     progress=False)  # fmt: skip
    curves = read_curves(tuned.path / TENSORBOARD)
    rates = [rate for _, rate in curves["learning_rate"]]
    assert rates[0] == pytest.approx(rates[9] / 10) and rates[9] == max(rates)  # the warm-up is on the curve
    assert [step for step, _ in curves["samples_per_s"]] == [19]


def test_bad_inputs(lift_raw, lift_default, tmp_path):
    with pytest.raises(VantageError, match="no obs/agentview_image"):
        train("bc", "cpu", [lift_raw], tmp_path / "x", overrides=TINY, progress=False)
    with pytest.raises(VantageError, match="not a Vantage policy checkpoint"):
        read_checkpoint(tmp_path)
    with pytest.raises(VantageError, match="unknown device"):
        train("bc", "cpu", [lift_default], tmp_path / "x", device="tpu", overrides=TINY, progress=False)
    assert not (tmp_path / "x").exists()


def test_cli_train_and_finetune(lift_default, lift_view, tmp_path):
    def vantage(*args):
        return subprocess.run([sys.executable, "-m", "vantage.cli.main", *args], capture_output=True, text=True)

    out = tmp_path / "bc0"
    # bc_rnn: its cpu preset has no crop, so it fits the 48 px test images (bc's crops 76 px)
    ok = vantage("train", "--policy", "bc_rnn", "--dataset", str(lift_default), "--out", str(out), "--steps", "2")
    assert ok.returncode == 0 and ok.stdout.startswith("trained"), ok.stderr
    tuned = vantage(
        "finetune", "--base", str(out), "--dataset", str(lift_default), "--dataset", str(lift_view),
        "--out", str(tmp_path / "ft"), "--steps", "2",
    )  # fmt: skip
    assert tuned.returncode == 0 and tuned.stdout.startswith("fine-tuned"), tuned.stderr
    assert "loss on D0 (train demos): π0 " in tuned.stdout and "warning" not in tuned.stderr
    broken = vantage(
        "finetune", "--base", str(out), "--dataset", str(lift_default), "--dataset", str(lift_view),
        "--out", str(tmp_path / "ft_broken"), "--steps", "3", "--lr", "1.0", "--warmup-steps", "0",
    )  # fmt: skip
    assert broken.returncode == 0, broken.stderr
    warnings = [line for line in broken.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "forgetting the default view" in warnings[0]
    for args, needle in [
        (("train", "--policy", "gail", "--dataset", str(lift_default), "--out", str(tmp_path / "y")), "unknown policy"),
        (
            ("train", "--policy", "bc", "--preset", "gpu", "--dataset", str(lift_default), "--out", "y"),
            "unknown preset",
        ),
        (("finetune", "--base", str(tmp_path), "--dataset", str(lift_default), "--out", "z"), "not a Vantage policy"),
    ]:
        bad = vantage(*args)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and needle in bad.stderr
