"""The spool of a long map: whole entries only, a job's own folder, kept only when worth going on from."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vantage.spool import Spool, spooled


def test_results_come_back_as_they_were_put(tmp_path: Path) -> None:
    spool = Spool(tmp_path)
    frames = np.arange(2 * 84 * 84 * 3, dtype=np.uint8).reshape(2, 84, 84, 3)
    spool.put(0, frames)
    spool.put(3, {"kept": True})
    found = spool.load(5)
    assert sorted(found) == [0, 3] and np.array_equal(found[0], frames) and found[3] == {"kept": True}
    assert sorted(spool.load(3)) == [0]  # a map over fewer items takes only its own
    assert not list(tmp_path.glob(".*.tmp"))


def test_an_unreadable_entry_is_dropped_and_computed_again(tmp_path: Path) -> None:
    spool = Spool(tmp_path)
    spool.put(0, "whole")
    spool.put(1, "cut short")
    entry = sorted(tmp_path.glob("*.npz"))[1]
    entry.write_bytes(entry.read_bytes()[:5])
    assert spool.load(2) == {0: "whole"} and len(spool) == 1


def test_the_folder_is_kept_after_a_failure_only_with_results_in_it(tmp_path: Path) -> None:
    out = tmp_path / "demos.hdf5"
    folder = tmp_path / ".demos.hdf5.partial"
    with pytest.raises(RuntimeError), spooled(out, "job") as spool:
        raise RuntimeError("stopped before any result")
    assert not folder.exists()
    with pytest.raises(RuntimeError), spooled(out, "job") as spool:
        spool.put(0, "done")
        raise RuntimeError("stopped after one")
    assert folder.is_dir()
    with spooled(out, "job") as spool:  # the same job finds it
        assert spool.load(2) == {0: "done"}
    assert not folder.exists()  # ended normally: removed


def test_another_jobs_folder_is_cleared_first(tmp_path: Path) -> None:
    out = tmp_path / "view.hdf5"
    with pytest.raises(RuntimeError), spooled(out, "render at (0, 0)") as spool:
        spool.put(0, "frames of (0, 0)")
        raise RuntimeError
    with pytest.raises(RuntimeError), spooled(out, "render at (30, 15)") as spool:
        assert spool.load(1) == {}
        raise RuntimeError


def test_a_write_the_disk_refused_clears_the_folder_whatever_it_holds(tmp_path: Path) -> None:
    """The error says nothing was kept, and the folder's space is what the disk lacks."""
    import errno

    from vantage.errors import VantageError
    from vantage.fileio import write_failure

    out = tmp_path / "view.hdf5"
    with pytest.raises(VantageError, match="No space left on device"), spooled(out, "render") as spool:
        spool.put(0, "frames")
        raise write_failure(out, OSError(errno.ENOSPC, "No space left on device"))
    assert not (tmp_path / ".view.hdf5.partial").exists()
