"""The finished items of a long map, kept one file each so that a stopped map, started again, skips them.

Collecting 200 NutAssemblySquare demonstrations or rendering 200 PickPlaceCan demos takes hours on
one core; a kill near the end must not cost them all. :func:`spooled` gives the map of a job that
writes ``out`` a :class:`Spool` in that job's work folder (``.<out name>.partial/``, see
:func:`~vantage.fileio.work_folder`); :func:`~vantage.execution.map_ordered` puts each result there as
it finishes and, on the next start, takes the ones found there instead of computing them again. A
result depends on its item alone (and the job's key on everything else), so a map that goes on ends
with what an unbroken one would have given.

Each result is pickled, compressed (zlib level 1: frames shrink several-fold for little time) and
written with :func:`~vantage.fileio.atomic_path`: an entry is whole or absent.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vantage.fileio import atomic_path, work_folder

_SUFFIX = ".pkl.z"


class Spool:
    """Results of a map by item index, in ``folder``."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def _path(self, index: int) -> Path:
        return self.folder / f"{index:06d}{_SUFFIX}"

    def put(self, index: int, result: Any) -> None:
        """Keep ``result`` as item ``index``'s (whole or not at all)."""
        with atomic_path(self._path(index)) as tmp:
            tmp.write_bytes(zlib.compress(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL), 1))

    def load(self, count: int) -> dict[int, Any]:
        """The kept results of items ``0 … count-1``; an entry that cannot be read is dropped (it is
        computed again)."""
        found: dict[int, Any] = {}
        for path in sorted(self.folder.glob(f"*{_SUFFIX}")):
            stem = path.name.removesuffix(_SUFFIX)
            if not stem.isdigit() or int(stem) >= count:
                continue
            try:
                found[int(stem)] = pickle.loads(zlib.decompress(path.read_bytes()))
            except Exception:  # truncated by a failing disk, or written by another version: zlib's, pickle's
                path.unlink(missing_ok=True)
        return found

    def __len__(self) -> int:
        return sum(1 for _ in self.folder.glob(f"*{_SUFFIX}"))


@contextlib.contextmanager
def spooled(out: str | os.PathLike[str], key: str) -> Iterator[Spool]:
    """The :class:`Spool` of the job ``key`` that writes ``out``: kept when the job stops early with at
    least one result in it, removed once the job has written ``out``."""
    with work_folder(out, key, keep=lambda folder: len(Spool(folder)) > 0) as folder:
        yield Spool(folder)
