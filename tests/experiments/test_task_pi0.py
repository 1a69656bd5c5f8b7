"""The task-π0 benchmark's folders: one π0 per task, family, demonstration count, change and noise."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "task_pi0"))

import task_pi0  # noqa: E402


def test_each_demonstration_count_trains_in_its_own_folder() -> None:
    """A 400-demo π0 must not resume (or overwrite) the 200-demo one's training."""
    folders = {task_pi0.policy_folder("PickPlaceCan", "act", None, 0.0, n).name for n in (200, 400)}
    assert folders == {"can_act", "can400_act"}


def test_label_and_noise_name_the_folder_too() -> None:
    folder = task_pi0.policy_folder("NutAssemblySquare", "act", "30 epochs", 0.2, 400)
    assert folder.name.startswith("square400_act-") and folder.name.endswith("-dart0.2")
    assert folder != task_pi0.policy_folder("NutAssemblySquare", "act", "30 epochs", 0.0, 400)


def test_a_missing_continue_from_folder_is_a_one_line_error(tmp_path: Path, monkeypatch) -> None:
    """A mistyped --continue-from stops before any collection or training, with the folder named."""
    missing = tmp_path / "square_act-dart0.2-25_epochs"
    argv = ["task_pi0.py", "--task", "NutAssemblySquare", "--continue-from", str(missing), "--set", "epochs=30",
            "--label", "30 epochs"]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    monkeypatch.setattr(task_pi0, "task_pi0", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(SystemExit) as stopped:
        task_pi0.main()
    message = str(stopped.value.code)
    assert message.startswith("error: ") and str(missing) in message and "\n" not in message


def test_eval_seeds_put_the_gate_seed_first() -> None:
    """Seed 0 is the gate's, so it leads whatever order the seeds are given in."""
    assert task_pi0.eval_seeds_from("1,0,2") == (0, 1, 2)
    assert task_pi0.eval_seeds_from("0") == (0,)


@pytest.mark.parametrize("text", ["1", "0,0", "0,-1", "0,one"])
def test_eval_seeds_without_the_gate_seed_or_malformed_are_one_line_errors(text: str) -> None:
    with pytest.raises(SystemExit) as stopped:
        task_pi0.eval_seeds_from(text)
    message = str(stopped.value.code)
    assert message.startswith(f"error: --eval-seeds {text}: ") and "\n" not in message


def test_other_seeds_cell_pools_every_seed() -> None:
    """The cell shows each further seed and the pool of all of them, seed 0 included."""
    cell = task_pi0.other_seeds({"0": {"successes": 32, "trials": 50}, "1": {"successes": 36, "trials": 50}})
    assert cell.startswith("seed 1: 36/50 = 72%") and "all: 68/100 = 68%" in cell
    assert task_pi0.other_seeds({"0": {"successes": 32, "trials": 50}}) == "—"
    assert task_pi0.other_seeds({}) == "—"
