"""Pretraining π0, content-addressed checkpoints, and the train / finetune CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from training_stops import Interrupted, crash_after, pass_loader, steps_per_pass
from vantage.errors import VantageError
from vantage.evaluation import CheckpointPolicy
from vantage.policies.robomimic_algos import BCPolicy
from vantage.safe_files import load_state, save_state
from vantage.training import OPTIMIZER, TENSORBOARD, WEIGHTS, load_policy, read_checkpoint, train, weights_digest
from vantage.training.finetune import finetune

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
    before = (pi0.path / WEIGHTS).stat().st_mtime_ns
    again = train("bc", "cpu", [lift_default], pi0.path, overrides=TINY, progress=False)
    assert again.reused and again.key == pi0.key
    assert (pi0.path / WEIGHTS).stat().st_mtime_ns == before
    with pytest.raises(VantageError, match="holds another run"):
        train("bc", "cpu", [lift_default], pi0.path, overrides={**TINY, "steps": 5}, seed=1, progress=False)


def test_a_checkpoint_of_other_policy_inputs_is_not_reused(pi0, lift_default, monkeypatch):
    """Same family, config, data and seed, but the policy would read other observations (code that derives
    the spec changed, say): the checkpoint's key covers its inputs, so it is refused, not fine-tuned on."""
    import dataclasses

    import vantage.training.pretrain as training

    derived = training.policy_spec(lift_default)
    other = dataclasses.replace(derived, low_dim=(*derived.low_dim, ("object", 10)))
    monkeypatch.setattr(training, "policy_spec", lambda path, camera="none": other)
    with pytest.raises(VantageError, match="holds another run"):
        train("bc", "cpu", [lift_default], pi0.path, overrides=TINY, progress=False)


def test_pi0_checkpoint_carries_its_optimizer_state(pi0):

    policy, _ = load_policy(pi0.path)
    states = load_state(pi0.path / OPTIMIZER)  # plain data: the restricted unpickler reads it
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
    with pytest.raises(VantageError, match=r"^device = tpu: use cpu, cuda or auto$"):
        train("bc", "cpu", [lift_default], tmp_path / "x", device="tpu", overrides=TINY, progress=False)
    assert not (tmp_path / "x").exists()


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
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
    aware = vantage(
        "finetune", "--base", str(out), "--dataset", str(lift_default), "--dataset", str(lift_view),
        "--out", str(tmp_path / "ft_aware"), "--steps", "2", "--camera", "plucker",
    )  # fmt: skip
    assert aware.returncode == 0 and "camera plucker" in aware.stdout, aware.stderr
    assert json.loads((tmp_path / "ft_aware" / "policy.json").read_text())["spec"]["camera"] == "plucker"
    broken = vantage(
        "finetune", "--base", str(out), "--dataset", str(lift_default), "--dataset", str(lift_view),
        "--out", str(tmp_path / "ft_broken"), "--steps", "3", "--lr", "1.0", "--warmup-steps", "0",
    )  # fmt: skip
    assert broken.returncode == 0, broken.stderr
    warnings = [line for line in broken.stderr.splitlines() if line.startswith("warning:")]
    assert any("forgetting the default view" in w for w in warnings)
    # a learning rate of 1 also wrecks the image encoder here, and the fine-tune says that too, in a line
    assert len(warnings) == 2 and any("image encoder is dead" in w for w in warnings)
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


def test_a_resumed_run_keeps_one_curve_and_its_total_time(lift_default, tmp_path, monkeypatch):
    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)
    per_pass = steps_per_pass("bc", "cpu", lift_default, TINY)
    overrides = {**TINY, "steps": 2 * per_pass + 10}
    crash_after(monkeypatch, BCPolicy, 2 * per_pass + 5)
    with pytest.raises(Interrupted):
        train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    saved = torch_load(tmp_path / ".pi0.partial" / training.RESUME_STATE)
    assert saved["step"] == len(saved["losses"]) == 2 * per_pass + 4 and saved["seconds"] > 0
    assert saved["into_pass"] == 4  # four batches into the third pass
    resumed = train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    assert resumed.meta["resumed_at_step"] == 2 * per_pass + 4
    assert resumed.meta["train_seconds"] >= saved["seconds"]
    curves = read_curves(resumed.path / TENSORBOARD)
    # the steps trained after the last saved state and before the crash are on the curve once, not twice
    assert [step for step, _ in curves["loss/total"]] == list(range(2 * per_pass + 10))
    assert curves["loss/total"][0][1] == pytest.approx(resumed.meta["first_loss"])


def test_a_state_saved_at_a_pass_end_in_the_first_layout_still_resumes(lift_default, tmp_path, monkeypatch):
    """States saved before a save could fall inside a pass held the loader's generator after the pass
    and the random streams at the top level; such a state goes on to the unbroken run's weights."""

    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)
    per_pass = steps_per_pass("bc", "cpu", lift_default, TINY)
    overrides = {**TINY, "steps": 2 * per_pass + 3}
    crash_after(monkeypatch, BCPolicy, per_pass + 1)
    with pytest.raises(Interrupted):
        train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    path = tmp_path / ".pi0.partial" / training.RESUME_STATE
    saved = torch_load(path)
    assert saved["step"] == saved["into_pass"] == per_pass
    loader = pass_loader("bc", "cpu", lift_default, TINY)
    loader.generator.set_state(saved["loader"])
    batches = iter(loader)
    training.skip_batches(batches, per_pass)
    assert next(batches, None) is None  # the pass runs out: its sampler has drawn all it draws
    first_layout = {k: v for k, v in saved.items() if k not in ("into_pass", "random")}
    first_layout.update(saved["random"], loader=loader.generator.get_state())
    save_state(first_layout, path)  # the first layout of the state, in the plain-data file
    resumed = train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    whole = train("bc", "cpu", [lift_default], tmp_path / "whole", overrides=overrides, progress=False)
    assert resumed.meta["resumed_at_step"] == per_pass
    assert resumed.meta["weights_sha256"] == whole.meta["weights_sha256"]


def test_a_run_with_loader_workers_goes_on_mid_pass_to_the_same_weights(lift_default, tmp_path, monkeypatch):
    """With DataLoader worker processes the skipped batches are loaded and dropped (their indices are
    handed out ahead); the resumed run still ends with the unbroken run's weights."""
    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)
    per_pass = steps_per_pass("bc", "cpu", lift_default, TINY)
    overrides = {**TINY, "num_workers": 1, "steps": per_pass + 4}
    crash_after(monkeypatch, BCPolicy, per_pass // 2 + 1)
    with pytest.raises(Interrupted):
        train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    assert torch_load(tmp_path / ".pi0.partial" / training.RESUME_STATE)["into_pass"] == per_pass // 2
    resumed = train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    whole = train("bc", "cpu", [lift_default], tmp_path / "whole", overrides=overrides, progress=False)
    assert resumed.meta["resumed_at_step"] == per_pass // 2
    assert resumed.meta["weights_sha256"] == whole.meta["weights_sha256"]


def test_a_partial_run_of_other_inputs_is_cleared_not_resumed(lift_default, tmp_path, monkeypatch):
    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)
    crash_after(monkeypatch, BCPolicy, steps_per_pass("bc", "cpu", lift_default, TINY) + 3)
    with pytest.raises(Interrupted):
        train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides={**TINY, "steps": 50}, progress=False)
    assert (tmp_path / ".pi0.partial" / training.RESUME_STATE).is_file()
    other = train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides={**TINY, "steps": 30}, progress=False)
    assert "resumed_at_step" not in other.meta and other.meta["steps"] == 30
    assert not (tmp_path / ".pi0.partial").exists()


def test_a_truncated_resume_state_starts_the_run_again(lift_default, tmp_path, monkeypatch):
    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)
    overrides = {**TINY, "steps": 30}
    crash_after(monkeypatch, BCPolicy, steps_per_pass("bc", "cpu", lift_default, TINY) + 3)
    with pytest.raises(Interrupted):
        train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    state = tmp_path / ".pi0.partial" / training.RESUME_STATE
    state.write_bytes(state.read_bytes()[:100])
    again = train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides=overrides, progress=False)
    whole = train("bc", "cpu", [lift_default], tmp_path / "whole", overrides=overrides, progress=False)
    assert "resumed_at_step" not in again.meta and again.meta["weights_sha256"] == whole.meta["weights_sha256"]
    curves = read_curves(again.path / TENSORBOARD)
    assert [step for step, _ in curves["loss/total"]] == list(range(30))  # the stopped attempt's points are gone


def test_an_interrupted_finetune_goes_on_to_the_same_weights(pi0, lift_default, lift_view, tmp_path, monkeypatch):
    import vantage.training.resume as training

    monkeypatch.setattr(training, "RESUME_EVERY_S", 0.0)
    overrides = {"steps": 60, "warmup_steps": 10}  # warm-up and cosine: the schedule must pick up at its step
    whole = finetune(pi0.path, [lift_default, lift_view], tmp_path / "whole", overrides=overrides, progress=False)
    crash_after(monkeypatch, BCPolicy, 50)
    with pytest.raises(Interrupted):
        finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides=overrides, progress=False)
    resumed = finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides=overrides, progress=False)
    assert resumed.meta["resumed_at_step"] > 0 and resumed.key == whole.key
    assert resumed.meta["weights_sha256"] == whole.meta["weights_sha256"]
    assert resumed.meta["d0_loss"] == whole.meta["d0_loss"]


def torch_load(path):
    return load_state(path)  # a resume state is plain data: the restricted unpickler reads it


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_a_killed_cli_training_goes_on_where_it_stopped(lift_default, tmp_path):
    """SIGKILL once a pass is saved; the same command again goes on from there to an unbroken run's weights."""
    import os
    import signal
    import time

    import vantage.training.resume as training

    out = tmp_path / "pi0"
    script = (
        "import sys, vantage.training.resume as t, vantage.cli.main as cli; t.RESUME_EVERY_S = 0; sys.exit(cli.main())"
    )
    command = [sys.executable, "-c", script, "train", "--policy", "bc", "--preset", "tiny", "--dataset",
               str(lift_default), "--out", str(out), "--steps", "300"]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    state = tmp_path / ".pi0.partial" / training.RESUME_STATE
    deadline = time.monotonic() + 300
    while not state.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert state.exists() and not out.exists(), "killed before its first saved pass, or after it finished"
    again = subprocess.run(command, capture_output=True, text=True)
    assert again.returncode == 0 and again.stdout.startswith("trained"), again.stderr
    assert "going on from step" in again.stderr
    whole = train("bc", "tiny", [lift_default], tmp_path / "whole", overrides={"steps": 300}, progress=False)
    resumed = read_checkpoint(out)
    assert resumed.meta["resumed_at_step"] > 0 and resumed.meta["weights_sha256"] == whole.meta["weights_sha256"]


ACT_TINY = {**{"encoder": "small_conv", "conv_channels": 8, "token_grid": 2, "hidden_dim": 32, "n_heads": 2},
            "feedforward_dim": 64, "n_encoder_layers": 1, "n_decoder_layers": 1, "n_vae_encoder_layers": 1,
            "latent_dim": 8, "seq_length": 5, "batch_size": 8, "steps": 2}  # fmt: skip


def test_acting_settings_change_how_a_checkpoint_acts_and_nothing_else(lift_default, tmp_path):
    act = train("act", "cpu", [lift_default], tmp_path / "act", overrides=ACT_TINY, progress=False)
    ensembled, _ = load_policy(act.path)
    open_loop, _ = load_policy(act.path, acting={"temporal_ensemble": False})
    assert ensembled.config.temporal_ensemble and not open_loop.config.temporal_ensemble
    assert open_loop.config.model_dump(exclude={"temporal_ensemble"}) == ensembled.config.model_dump(
        exclude={"temporal_ensemble"}
    )
    assert weights_digest(open_loop) == weights_digest(ensembled)
    as_acted = CheckpointPolicy(str(act.path), acting=(("temporal_ensemble", False),))
    assert as_acted.describe() != CheckpointPolicy(str(act.path)).describe()  # its evaluations are keyed apart
    obs = {k: v[0, 0].numpy() for k, v in next(iter(_act_batches(ensembled, lift_default)))["obs"].items()}
    for policy in (ensembled, open_loop):
        policy.reset()
        for _ in range(5):  # one chunk of 5 actions
            policy.act(obs)
    assert (ensembled.n_chunks, open_loop.n_chunks) == (5, 1)  # a chunk a step, against one per chunk
    with pytest.raises(VantageError, match="not a setting of how a trained act policy acts"):
        load_policy(act.path, acting={"learning_rate": 1.0})
    with pytest.raises(VantageError, match=r"^acting settings: ensemble_m: "):
        load_policy(act.path, acting={"ensemble_m": -1})


def _act_batches(policy, dataset):
    from vantage.policies.batches import batch_loader, training_dataset

    data = training_dataset([dataset], policy.spec, frame_stack=1, seq_length=policy.config.seq_length)
    return batch_loader(data, 1, seed=0)


def test_cli_evaluate_refuses_an_acting_setting_the_family_lacks(pi0):
    bad = subprocess.run(
        [sys.executable, "-m", "vantage.cli.main", "evaluate", "--policy", str(pi0.path), "--task", "Lift",
         "--views", "0,0", "--rollouts", "1", "--acting", "temporal_ensemble=false"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "not a setting of how a trained bc policy acts (none: it acts as it was trained)" in bad.stderr
