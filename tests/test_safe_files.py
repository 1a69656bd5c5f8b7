"""Checkpoints and spools hold plain data: a pickled payload is refused without running, old layouts convert."""

import json
import pickle
import re
import shutil
import zlib

import numpy as np
import pytest
import torch

from vantage.cli.main import main
from vantage.errors import VantageError
from vantage.evaluation import RolloutResult
from vantage.fileio import file_digest
from vantage.safe_files import (
    UnsafeFile,
    from_plain_bytes,
    load_state,
    load_weights,
    plain_bytes,
    save_state,
    save_weights,
)
from vantage.spool import Spool
from vantage.training import END_STATE, LEGACY_WEIGHTS, OPTIMIZER, WEIGHTS, load_policy, state_digest, train

TINY = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "steps": 4, "crop": None}


class Payload:
    """What an attacker pickles: unpickling it writes a file (it would run any command)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('ran')",))


@pytest.fixture(scope="module")
def pi0(lift_default, tmp_path_factory):
    """A tiny π0 with its optimizer and end state."""
    return train("bc", "cpu", [lift_default], tmp_path_factory.mktemp("safe") / "pi0", overrides=TINY, progress=False)


def _copy(pi0, tmp_path, name="copy"):
    out = tmp_path / name
    shutil.copytree(pi0.path, out)
    return out


def _plant(folder, name, payload, digest_field=None):
    """Replace ``name`` in the checkpoint with a pickled payload and update its digest, as an attacker would."""
    (folder / name).write_bytes(pickle.dumps(payload))
    meta = json.loads((folder / "policy.json").read_text())
    if digest_field:
        meta[digest_field] = file_digest(folder / name)
    (folder / "policy.json").write_text(json.dumps(meta))


def test_weights_round_trip_as_saved_with_their_digest(tmp_path):
    state = {"nets": {"w": torch.randn(3, 4), "b": torch.zeros(4, dtype=torch.float16)}, "epoch": 7,
             "stats": {"mean": np.arange(5, dtype=np.float32), "ids": np.array([1, 2], dtype=np.uint32)},
             "shape": (3, 4), "none": None}  # fmt: skip
    save_weights(state, tmp_path / "model.safetensors")
    back = load_weights(tmp_path / "model.safetensors")
    assert state_digest(back) == state_digest(state)
    assert back["epoch"] == 7 and back["shape"] == (3, 4) and back["stats"]["ids"].dtype == np.uint32
    from safetensors.torch import load_file

    assert set(load_file(tmp_path / "model.safetensors")) >= {"nets/w", "nets/b"}  # readable by any safetensors tool


def test_a_pickled_state_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "ran"
    (tmp_path / "state.pt").write_bytes(pickle.dumps({"x": Payload(marker)}))
    with pytest.raises(UnsafeFile, match=r"not plain data.*could run code"):
        load_state(tmp_path / "state.pt")
    torch.save({"x": Payload(marker)}, tmp_path / "torch.pt")  # the same, through torch.save
    with pytest.raises(UnsafeFile, match="not plain data"):
        load_state(tmp_path / "torch.pt")
    (tmp_path / "model.safetensors").write_bytes(pickle.dumps(Payload(marker)))
    with pytest.raises(UnsafeFile, match="not a Vantage safetensors weights file"):
        load_weights(tmp_path / "model.safetensors")
    assert not marker.exists()
    numpy_state = ("MT19937", np.arange(624, dtype=np.uint32), 624, 0, 0.0)
    save_state({"random": numpy_state, "steps": [1, 2]}, tmp_path / "plain.pt")
    back = load_state(tmp_path / "plain.pt")
    assert back["random"][0] == "MT19937" and np.array_equal(back["random"][1], numpy_state[1])


@pytest.mark.parametrize(
    ("name", "field", "command"),
    [
        (WEIGHTS, "weights_file_sha256", "evaluate"),
        (OPTIMIZER, "optimizer_sha256", "finetune"),
        (END_STATE, "end_state_sha256", "continue"),
        (LEGACY_WEIGHTS, None, "run"),
    ],
)
def test_every_command_refuses_a_checkpoint_carrying_a_pickle_in_one_line(
    pi0, lift_default, tmp_path, capsys, name, field, command
):
    marker = tmp_path / "ran"
    folder = _copy(pi0, tmp_path)
    if name == LEGACY_WEIGHTS:  # an old-layout checkpoint whose weights.pt carries the payload
        (folder / WEIGHTS).unlink()
    _plant(folder, name, Payload(marker), field)
    argv = {
        "evaluate": ["evaluate", "--policy", str(folder), "--task", "Lift", "--views", "0,0", "--rollouts", "1",
                     "--size", "48"],
        "finetune": ["finetune", "--base", str(folder), "--dataset", str(lift_default), "--out", str(tmp_path / "ft"),
                     "--steps", "1", "--optimizer-state", "base"],
        "continue": ["train", "--continue-from", str(folder), "--dataset", str(lift_default),
                     "--out", str(tmp_path / "longer"), "--steps", "8"],
    }.get(command)  # fmt: skip
    if command == "run":
        config = tmp_path / "run.yaml"
        config.write_text(json.dumps({
            "name": "unsafe", "task": "Lift", "image_size": 48, "demos": {"episodes": 2, "seed": 0},
            "policy": {"family": "bc", "preset": "cpu", "checkpoint": str(folder)},
            "evaluation": {"views": [[0, 0]], "rollouts": 1, "horizon": 2, "dynamic": False},
            "study": {"strategy": "random", "n_init": 1, "rounds": 0, "q": 1},
            "execution": {"executor": "local", "workers": 1},
        }))  # fmt: skip
        argv = ["run", str(config), "--out", str(tmp_path / "run")]
    assert main(argv) == 2
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not re.search(r"\d+%\|", line)]
    assert len(err) == 1 and err[0].startswith("vantage: error:"), err  # progress bars aside
    assert "could run code" in err[0] or "not a Vantage safetensors" in err[0], err[0]
    assert not marker.exists()
    assert not (tmp_path / "ft").exists() and not (tmp_path / "longer").exists()


def test_an_old_layout_checkpoint_converts_once_when_trusted_and_acts_the_same(pi0, tmp_path, capsys):
    folder = _copy(pi0, tmp_path)
    policy, checkpoint = load_policy(folder)
    # the layout before plain data: the weights and the end state as pickles (numpy arrays in the end state)
    torch.save(policy.state_dict(), folder / LEGACY_WEIGHTS)
    (folder / WEIGHTS).unlink()
    torch.save(load_state(folder / END_STATE), folder / END_STATE)
    meta = json.loads((folder / "policy.json").read_text())
    meta.update(
        weights_file_sha256=file_digest(folder / LEGACY_WEIGHTS), end_state_sha256=file_digest(folder / END_STATE)
    )
    (folder / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(VantageError, match=r"old layout.*vantage checkpoint convert .* --trust"):
        load_policy(folder)
    assert main(["checkpoint", "convert", str(folder)]) == 2
    assert "--trust" in capsys.readouterr().err
    assert main(["checkpoint", "convert", str(folder), "--trust"]) == 0
    assert not (folder / LEGACY_WEIGHTS).exists() and (folder / WEIGHTS).is_file()
    converted, again = load_policy(folder)
    assert again.key == checkpoint.key and again.meta["weights_sha256"] == checkpoint.meta["weights_sha256"]
    spec, rng = policy.spec, np.random.default_rng(0)
    obs = {spec.image_key: rng.integers(0, 255, (1, spec.image_size, spec.image_size, 3), dtype=np.uint8),
           **{key: rng.random((1, dim)) for key, dim in spec.low_dim}}  # fmt: skip
    policy.reset(1), converted.reset(1)
    torch.manual_seed(0)
    first = policy.act_batch(obs, [0])
    torch.manual_seed(0)
    assert np.array_equal(first, converted.act_batch(obs, [0]))
    load_state(folder / END_STATE)  # now plain data
    assert main(["checkpoint", "convert", str(folder), "--trust"]) == 2  # nothing left to convert


def test_even_a_trusted_conversion_never_runs_a_payload(pi0, tmp_path, capsys):
    folder = _copy(pi0, tmp_path)
    (folder / WEIGHTS).unlink()
    marker = tmp_path / "ran"
    torch.save({"w": torch.zeros(2), "x": Payload(marker)}, folder / LEGACY_WEIGHTS)
    assert main(["checkpoint", "convert", str(folder), "--trust"]) == 2
    assert "beyond tensors and numpy arrays" in capsys.readouterr().err and not marker.exists()
    assert (folder / LEGACY_WEIGHTS).is_file() and not (folder / WEIGHTS).exists()  # left as it was


def test_a_spool_keeps_plain_data_and_drops_what_is_not(tmp_path, capsys):
    spool = Spool(tmp_path, types=(RolloutResult,))
    results = [RolloutResult(0, 3, True, 41, None, {"render": 0.5}), RolloutResult(1, 3, False, 200, [1.0, 2.0])]
    spool.put(0, results)
    spool.put(1, {"frames": np.zeros((2, 8, 8, 3), dtype=np.uint8), "name": ("demo", 4)})
    marker = tmp_path / "ran"
    (tmp_path / "000002.pkl.z").write_bytes(zlib.compress(pickle.dumps(Payload(marker))))  # a spool from before
    np.savez(tmp_path / "000003.npz", tree=np.array([Payload(marker)], dtype=object))  # a pickled array
    found = spool.load(4)
    assert found[0] == results and found[1]["name"] == ("demo", 4) and found[1]["frames"].shape == (2, 8, 8, 3)
    assert sorted(found) == [0, 1] and not marker.exists()
    assert "dropped 2 kept result(s) that are not plain data" in capsys.readouterr().err
    with pytest.raises(ValueError, match="not among the spool's types"):
        from_plain_bytes(plain_bytes(results), types=())
    with pytest.raises(ValueError, match="not plain data"):
        plain_bytes({"x": Payload(marker)})
