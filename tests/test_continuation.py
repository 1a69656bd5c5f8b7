"""Training a finished π0 for longer: from its saved end, the run trained from step 0; from an older
checkpoint, its weights and optimizer with the loader's place drawn again."""

import json
import subprocess
import sys

import pytest
import torch

from training_stops import pass_loader, steps_per_pass
from vantage.errors import VantageError
from vantage.safe_files import load_state
from vantage.training import END_STATE, read_checkpoint, train
from vantage.training.continuation import loader_place, train_longer
from vantage.training.finetune import finetune

#: ACT draws from the global random streams at every step (dropout, the VAE's noise): a continuation
#: that lost them would not end with the unbroken run's weights
ACT_TINY = {"batch_size": 8}
BC_TINY = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "crop": None}


def act(d0, out, steps):
    return train("act", "tiny", [d0], out, overrides={**ACT_TINY, "steps": steps}, progress=False)


@pytest.fixture(scope="module")
def per_pass(lift_default):
    return steps_per_pass("act", "tiny", lift_default, ACT_TINY)


@pytest.mark.parametrize("where", ["mid-pass", "at a pass end"])
def test_a_longer_run_from_a_saved_end_is_the_run_trained_from_step_0(lift_default, tmp_path, per_pass, where):
    short_steps = per_pass + 3 if where == "mid-pass" else per_pass
    short = act(lift_default, tmp_path / "short", short_steps)
    assert (short.path / END_STATE).is_file() and "end_state_sha256" in short.meta
    whole = act(lift_default, tmp_path / "whole", 2 * per_pass + 5)
    longer = train_longer(short.path, [lift_default], tmp_path / "longer", steps=2 * per_pass + 5, progress=False)
    assert longer.meta["weights_sha256"] == whole.meta["weights_sha256"] != short.meta["weights_sha256"]
    assert longer.key == whole.key and longer.meta["steps"] == 2 * per_pass + 5
    assert longer.meta["resumed_at_step"] == short_steps and longer.meta["first_loss"] == whole.meta["first_loss"]
    assert longer.meta["continued_from"] == {
        "path": str(short.path), "key": short.key, "steps": short_steps, "exact": True,
    }  # fmt: skip


def test_the_loaders_place_is_drawn_again_as_training_left_it(lift_default, tmp_path, per_pass):
    for steps in (3, per_pass, per_pass + 3, 2 * per_pass):
        short = act(lift_default, tmp_path / f"short{steps}", steps)
        saved = load_state(short.path / END_STATE)
        pass_start, into_pass = loader_place(pass_loader("act", "tiny", lift_default, ACT_TINY), steps)
        assert into_pass == saved["into_pass"] and torch.equal(pass_start, saved["loader"]), steps


def without_end_state(checkpoint):
    """The checkpoint as one written before checkpoints kept their end state."""
    (checkpoint.path / END_STATE).unlink()
    meta_path = checkpoint.path / "policy.json"
    meta = json.loads(meta_path.read_text())
    del meta["end_state_sha256"]
    meta_path.write_text(json.dumps(meta))
    return read_checkpoint(checkpoint.path)


def test_an_older_checkpoint_goes_on_from_its_weights_under_a_key_of_its_own(lift_default, tmp_path, per_pass):
    total = 2 * per_pass + 5
    old = without_end_state(act(lift_default, tmp_path / "short", per_pass + 3))
    whole = act(lift_default, tmp_path / "whole", total)
    longer = train_longer(old.path, [lift_default], tmp_path / "longer", steps=total, progress=False)
    assert longer.key != whole.key and longer.meta["continued_from"]["exact"] is False
    assert longer.meta["steps"] == total and longer.meta["resumed_at_step"] == per_pass + 3
    assert longer.meta["weights_sha256"] not in (whole.meta["weights_sha256"], old.meta["weights_sha256"])
    assert longer.meta["train_seconds"] > old.meta["train_seconds"]


def test_an_older_checkpoint_of_a_run_without_random_draws_goes_on_to_the_unbroken_weights(lift_default, tmp_path):
    """BC without crops draws nothing from the global streams: with the loader's place drawn again and
    Adam's moments loaded, its continuation is the unbroken run, which shows both are right."""
    per_pass = steps_per_pass("bc", "cpu", lift_default, BC_TINY)
    short = train("bc", "cpu", [lift_default], tmp_path / "short", overrides={**BC_TINY, "steps": per_pass + 2},
                  progress=False)  # fmt: skip
    old = without_end_state(short)
    whole = train("bc", "cpu", [lift_default], tmp_path / "whole", overrides={**BC_TINY, "steps": 2 * per_pass + 1},
                  progress=False)  # fmt: skip
    longer = train_longer(old.path, [lift_default], tmp_path / "longer", steps=2 * per_pass + 1, progress=False)
    assert longer.meta["weights_sha256"] == whole.meta["weights_sha256"] and longer.key != whole.key


def test_what_cannot_be_trained_longer(lift_default, lift_view, tmp_path, per_pass):
    short = act(lift_default, tmp_path / "short", 4)
    with pytest.raises(VantageError, match="trains 4: ask for more epochs or steps"):
        train_longer(short.path, [lift_default], tmp_path / "same", steps=4, progress=False)
    with pytest.raises(VantageError, match="trained on other data"):
        train_longer(short.path, [lift_view], tmp_path / "other", steps=8, progress=False)
    with pytest.raises(VantageError, match="say how long the longer run is, in epochs or steps"):
        train_longer(short.path, [lift_default], tmp_path / "unsaid", progress=False)
    tuned = finetune(short.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 2}, progress=False)
    with pytest.raises(VantageError, match="a fine-tune: only a π0"):
        train_longer(tuned.path, [lift_default], tmp_path / "x", steps=8, progress=False)
    (short.path / END_STATE).write_bytes(b"cut short")
    with pytest.raises(VantageError, match="do not match their recorded digests"):
        train_longer(short.path, [lift_default], tmp_path / "y", steps=8, progress=False)
    assert not any((tmp_path / name).exists() for name in ("same", "other", "unsaid", "x", "y"))


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_cli_trains_a_pi0_longer(lift_default, tmp_path):
    def vantage(*args):
        return subprocess.run([sys.executable, "-m", "vantage.cli.main", *args], capture_output=True, text=True)

    short = tmp_path / "short"
    assert vantage("train", "--policy", "act", "--preset", "tiny", "--dataset", str(lift_default), "--out",
                   str(short), "--steps", "3").returncode == 0  # fmt: skip
    ok = vantage("train", "--continue-from", str(short), "--steps", "6", "--dataset", str(lift_default),
                 "--out", str(tmp_path / "longer"))  # fmt: skip
    assert ok.returncode == 0 and ok.stdout.startswith("trained on"), ok.stderr
    assert "going on from step 3 of 6, the end of the shorter run it goes on from" in ok.stderr
    assert read_checkpoint(tmp_path / "longer").meta["steps"] == 6
    bad = vantage("train", "--continue-from", str(short), "--policy", "bc", "--steps", "6", "--dataset",
                  str(lift_default), "--out", str(tmp_path / "z"))  # fmt: skip
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "drop --policy" in bad.stderr
    unnamed = vantage("train", "--dataset", str(lift_default), "--out", str(tmp_path / "z"))
    assert unnamed.returncode == 2 and "--policy: name the family" in unnamed.stderr
