"""The π0 the quickstart ships: whole, a π0, fitting the quickstart's images, and refused when edited."""

import shutil
from pathlib import Path

import pytest

from vantage.errors import VantageError
from vantage.pipeline.config import load_config
from vantage.pipeline.jobs import BaseJob
from vantage.pipeline.run import check_checkpoint_fits
from vantage.training import checkpoint_intact, read_checkpoint

ROOT = Path(__file__).resolve().parents[2]


def quickstart_config():
    cfg = load_config(ROOT / "configs/quickstart.yaml")
    shipped = ROOT / cfg.policy.checkpoint  # the config names it from the repository root, where `make demo` runs
    return cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"checkpoint": str(shipped)})})


def test_the_quickstart_ships_a_whole_pi0_that_fits_its_images():
    cfg = quickstart_config()
    ckpt = read_checkpoint(cfg.policy.checkpoint)
    assert checkpoint_intact(ckpt.path) and ckpt.meta["base"] is None
    assert (ckpt.meta["family"], ckpt.meta["preset"]) == (cfg.policy.family, cfg.policy.preset)
    check_checkpoint_fits(cfg)
    other = cfg.model_copy(update={"image_size": 64})
    with pytest.raises(VantageError, match="trained on 84 px images of render profile 'faces50'") as error:
        check_checkpoint_fits(other)
    assert "set image_size: 84" in str(error.value) and "\n" not in str(error.value)


def test_an_edited_copy_of_the_shipped_pi0_is_refused(tmp_path):
    cfg = quickstart_config()
    copy = tmp_path / "pi0"
    shutil.copytree(cfg.policy.checkpoint, copy)
    cfg = cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"checkpoint": str(copy)})})
    assert BaseJob(cfg, str(tmp_path / "run"), "unused-d0.hdf5").run() == str(copy)
    weights = copy / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[-100] ^= 0x01  # one bit of the last tensor
    weights.write_bytes(bytes(data))
    with pytest.raises(VantageError, match="weights do not match the digest") as error:
        BaseJob(cfg, str(tmp_path / "run"), "unused-d0.hdf5").run()
    assert "\n" not in str(error.value)


def test_run_check_reads_the_files_the_config_names(tmp_path, monkeypatch, capsys):
    """`vantage run --check` from the repository root finds the shipped π0; from elsewhere, one line says why not."""
    from vantage.cli.main import main

    monkeypatch.chdir(ROOT)
    assert main(["run", "configs/quickstart.yaml", "--check"]) == 0
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(ROOT / "configs/quickstart.yaml"), "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert "policy.checkpoint checkpoints/lift_bc_cpu_faces50: no such folder" in err and "\n" not in err


@pytest.mark.parametrize(
    ("folder", "epochs"), [("can400_act_cpu_16epochs", 16), ("square200_dart0.2_act_cpu_25epochs", 25)]
)
def test_the_shipped_task_pi0s_are_whole_and_can_be_trained_on_exactly(folder: str, epochs: int):
    """PickPlaceCan's and NutAssemblySquare's ACT π0s ship with their end state: training one on is the longer run."""
    ckpt = read_checkpoint(ROOT / "checkpoints" / folder)
    assert checkpoint_intact(ckpt.path) and ckpt.meta["base"] is None
    assert (ckpt.meta["family"], ckpt.meta["preset"], ckpt.meta["config"]["epochs"]) == ("act", "cpu", epochs)
    assert (ckpt.meta["spec"]["image_size"], ckpt.meta["spec"]["render_profile"]) == (84, "faces50")
    assert (ckpt.path / "end_state.pt").exists() and ckpt.meta["end_state_sha256"]


def test_a_given_pi0_is_keyed_by_its_weights_not_its_folder(tmp_path):
    """A copy of the shipped π0 elsewhere (another clone, a moved folder) keys every fine-tune as the original
    does; other weights key them apart."""
    from vantage.pipeline.jobs import base_key, finetune_key
    from vantage.viewpoints import Viewpoint

    cfg = quickstart_config()
    copy = tmp_path / "elsewhere" / "pi0"
    shutil.copytree(cfg.policy.checkpoint, copy)
    moved = cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"checkpoint": str(copy)})})
    assert base_key(moved) == base_key(cfg)
    assert finetune_key(moved, [Viewpoint(30, 0)]) == finetune_key(cfg, [Viewpoint(30, 0)])
    act = ROOT / "checkpoints" / "lift_act_cpu_faces50"
    other = cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"checkpoint": str(act)})})
    assert base_key(other) != base_key(cfg)
