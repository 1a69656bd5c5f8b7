"""The task fine-tune benchmark: π0's D0 is found by what it was trained on, and bad arguments stop early."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "task_finetune"))

import task_finetune  # noqa: E402
from vantage.errors import VantageError  # noqa: E402
from vantage.fileio import file_digest  # noqa: E402


def _data(tmp_path: Path) -> tuple[Path, Path]:
    """Two collections whose default-view files share a name but not their bytes."""
    right, other = tmp_path / "data" / "can400" / "view_0_0.hdf5", tmp_path / "data" / "can200" / "view_0_0.hdf5"
    for path, text in ((right, "the one π0 saw"), (other, "another collection")):
        path.parent.mkdir(parents=True)
        path.write_text(text)
    return right, other


def test_d0_is_the_file_whose_digest_pi0_recorded(tmp_path: Path, monkeypatch) -> None:
    right, _ = _data(tmp_path)
    meta = {"base": None, "datasets": [{"name": "view_0_0.hdf5", "sha256": file_digest(right)}]}
    monkeypatch.setattr(task_finetune, "ROOT", tmp_path)
    monkeypatch.setattr(task_finetune, "read_checkpoint", lambda _: SimpleNamespace(meta=meta))
    assert task_finetune.trained_on(Path("pi0")) == right


def test_a_d0_not_under_data_is_an_error_naming_the_fix(tmp_path: Path, monkeypatch) -> None:
    _data(tmp_path)
    meta = {"base": None, "datasets": [{"name": "view_0_0.hdf5", "sha256": "0" * 64}]}
    monkeypatch.setattr(task_finetune, "ROOT", tmp_path)
    monkeypatch.setattr(task_finetune, "read_checkpoint", lambda _: SimpleNamespace(meta=meta))
    with pytest.raises(VantageError, match=r"not under data/: run its task_pi0\.py command first"):
        task_finetune.trained_on(Path("pi0"))


def test_a_fine_tune_is_refused_as_pi0(monkeypatch) -> None:
    meta = {"base": {"path": "pi0"}, "datasets": []}
    monkeypatch.setattr(task_finetune, "read_checkpoint", lambda _: SimpleNamespace(meta=meta))
    with pytest.raises(VantageError, match="a fine-tune: give π0 itself"):
        task_finetune.trained_on(Path("ft"))


@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["--epochs", "1,0"], "every count must be ≥ 1"),
        (["--epochs", "one"], "give comma-separated counts"),
        (["--view", "200,0"], "outside Θ"),
        (["--view", "10"], "write it as h,v"),
        (["--base-fraction", "1"], "0 ≤ F < 1"),
        (["--base-fraction", "-0.1"], "0 ≤ F < 1"),
    ],
)
def test_bad_arguments_are_one_line_errors_before_any_work(argv: list[str], problem: str, monkeypatch) -> None:
    monkeypatch.setattr(sys, "argv", ["task_finetune.py", "--pi0", "pi0", "--task", "PickPlaceCan", *argv])
    monkeypatch.setattr(task_finetune, "arm", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(SystemExit) as stopped:
        task_finetune.main()
    message = str(stopped.value.code)
    assert message.startswith("error: ") and problem in message and "\n" not in message


def test_a_share_of_d0_is_its_own_arm_and_the_share_by_size_keeps_its_old_name(monkeypatch) -> None:
    monkeypatch.setattr(task_finetune, "read_checkpoint", lambda _: SimpleNamespace(key="k"))
    view = task_finetune.Viewpoint(77.14, 30.0)
    by_size = task_finetune.arm_name(Path("pi0"), view, 200, 1)
    assert by_size == "k [77.14, 30.0] first 200: D0 ∪ Dθ, 1 epochs"  # the name results recorded before
    assert task_finetune.arm_name(Path("pi0"), view, 200, 1, 0.25) == by_size + ", D0 share 0.25"
    assert task_finetune.arm_name(Path("pi0"), view, 200, None, 0.25) == "k [77.14, 30.0] first 200: π0"
    assert task_finetune.finetune_overrides(1, None) == {"epochs": 1}
    assert task_finetune.finetune_overrides(2, 0.25) == {"epochs": 2, "base_fraction": 0.25}


def test_the_table_shows_each_arms_share() -> None:
    one, two, nine = ({"successes": n, "trials": 30} for n in (1, 2, 9))
    base = {"task": "PickPlaceCan", "pi0": "p", "view": [77.14, 30.0], "per_view": 200, "steps": 10,
            "finetune_seconds_recorded": 60, "d0_loss_ratio": 0.8, "at θ": one, "at (0, 0)": two}  # fmt: skip
    arms = {"a": {**base, "epochs": 1}, "b": {**base, "epochs": 1, "base_fraction": 0.25, "at θ": nine}}
    rows = [line for line in task_finetune.markdown({"arms": arms}).splitlines() if line.startswith("| PickPlaceCan")]
    assert [row.split(" | ")[5] for row in rows] == ["by size", "0.25"]
    assert "| 9/30 = 30% [17, 48] | 2/30 = 7% [2, 21] |" in rows[1]
