"""Training arithmetic: bf16 mixed precision reaches every step of π0 and of its fine-tunes, and keys
written before the setting existed stay as they were."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from vantage.policies import get_family
from vantage.policies.base import key_values
from vantage.policies.robomimic_algos import BCPolicy
from vantage.training import load_policy, run_key, train, weights_digest
from vantage.training.finetune import finetune

ROOT = Path(__file__).resolve().parents[1]
BF16 = {"precision": "bf16"}
TINY = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "steps": 3, "crop": None}


@pytest.fixture
def step_dtypes(monkeypatch):
    """The autocast dtype each BC training step ran under (None: no autocast)."""
    seen: list[torch.dtype | None] = []
    original = BCPolicy.train_step

    def recording(self, batch):
        seen.append(torch.get_autocast_dtype("cpu") if torch.is_autocast_enabled("cpu") else None)
        return original(self, batch)

    monkeypatch.setattr(BCPolicy, "train_step", recording)
    return seen


def test_bf16_reaches_every_training_step_and_fp32_none(lift_default, tmp_path, step_dtypes):
    train("bc", "cpu", [lift_default], tmp_path / "fp32", overrides=TINY, progress=False)
    assert step_dtypes == [None] * 3
    step_dtypes.clear()
    bf16 = train("bc", "cpu", [lift_default], tmp_path / "bf16", overrides={**TINY, **BF16}, progress=False)
    assert step_dtypes == [torch.bfloat16] * 3
    assert bf16.meta["config"]["precision"] == "bf16"


def test_bf16_is_another_run_deterministic_in_itself(lift_default, tmp_path):
    fp32 = train("bc", "cpu", [lift_default], tmp_path / "fp32", overrides=TINY, progress=False)
    runs = [
        train("bc", "cpu", [lift_default], tmp_path / f"bf16_{i}", overrides={**TINY, **BF16}, progress=False)
        for i in range(2)
    ]
    assert runs[0].key == runs[1].key != fp32.key
    digests = [weights_digest(load_policy(c.path)[0]) for c in (fp32, *runs)]
    assert digests[1] == digests[2] != digests[0]


def test_finetunes_take_pi0s_precision_unless_told(lift_default, lift_view, tmp_path, step_dtypes):
    pi0 = train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides={**TINY, **BF16}, progress=False)
    data = [lift_default, lift_view]
    step_dtypes.clear()
    inherited = finetune(pi0.path, data, tmp_path / "ft", overrides={"steps": 2}, progress=False)
    assert step_dtypes == [torch.bfloat16] * 2
    step_dtypes.clear()
    told = finetune(pi0.path, data, tmp_path / "ft32", overrides={"steps": 2, "precision": "fp32"}, progress=False)
    assert step_dtypes == [None] * 2 and told.key != inherited.key


def test_keys_from_before_the_setting_stay():
    """The shipped π0 was trained before ``precision`` existed: its recorded key is the key its inputs
    give now, and a fine-tune's settings at their defaults enter its key without the new field."""
    meta = json.loads((ROOT / "checkpoints/lift_bc_cpu_faces50/policy.json").read_text())
    family = get_family(meta["family"])
    config = family.config(meta["preset"], None)
    payload = {"family": meta["family"], "config": key_values(config), "datasets": meta["datasets"],
               "seed": meta["seed"], "base": None, "spec": meta["spec"]}  # fmt: skip
    assert "precision" not in meta["config"] and run_key(payload) == meta["key"]
    settings = family.finetune_settings("cpu", None)
    # the settings added later (precision, the fine-tune's camera) enter no key at their defaults
    assert key_values(settings) == settings.model_dump(mode="json", exclude={"precision", "camera"})
    assert key_values(family.finetune_settings("cpu", {"precision": "bf16"}))["precision"] == "bf16"


def test_cli_precision(lift_default, tmp_path):
    def vantage(*args):
        return subprocess.run([sys.executable, "-m", "vantage.cli.main", *args], capture_output=True, text=True)

    out = tmp_path / "rnn"
    ok = vantage("train", "--policy", "bc_rnn", "--dataset", str(lift_default), "--out", str(out), "--steps", "2",
                 "--precision", "bf16")  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert json.loads((out / "policy.json").read_text())["config"]["precision"] == "bf16"
    longer = tmp_path / "x"
    refused = vantage("train", "--continue-from", str(out), "--dataset", str(lift_default), "--out", str(longer),
                      "--steps", "4", "--precision", "fp32")  # fmt: skip
    assert refused.returncode == 2 and "drop --policy, --seed and --precision" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and not longer.exists()
