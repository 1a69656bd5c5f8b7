"""The task fine-tune benchmark: π0's D0 is found by what it was trained on, and bad arguments stop early."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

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
    ],
)
def test_bad_arguments_are_one_line_errors_before_any_work(argv: list[str], problem: str, monkeypatch) -> None:
    monkeypatch.setattr(sys, "argv", ["task_finetune.py", "--pi0", "pi0", "--task", "PickPlaceCan", *argv])
    monkeypatch.setattr(task_finetune, "arm", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(SystemExit) as stopped:
        task_finetune.main()
    message = str(stopped.value.code)
    assert message.startswith("error: ") and problem in message and "\n" not in message
