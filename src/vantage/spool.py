"""The finished items of a long map, kept one file each so that a stopped map, started again, skips them.

Collecting 200 NutAssemblySquare demonstrations or rendering 200 PickPlaceCan demos takes hours on
one core; a kill near the end must not cost them all. :func:`spooled` gives the map of a job that
writes ``out`` a :class:`Spool` in that job's work folder (``.<out name>.partial/``, see
:func:`~vantage.fileio.work_folder`); :func:`~vantage.execution.map_ordered` puts each result there as
it finishes and, on the next start, takes the ones found there instead of computing them again. A
result depends on its item alone (and the job's key on everything else), so a map that goes on ends
with what an unbroken one would have given.

Each result is kept as plain data (:func:`vantage.safe_files.plain_bytes`: arrays in a compressed
``.npz``, the rest as JSON; the dataclasses the caller names are rebuilt from their fields), written
with :func:`~vantage.fileio.atomic_path`: an entry is whole or absent. Nothing in a spool is unpickled:
an entry that is not plain data (a pickle from before, a foreign file) is dropped with a note and its
item computed again.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from vantage.fileio import atomic_path, work_folder
from vantage.safe_files import from_plain_bytes, plain_bytes

_SUFFIX = ".npz"
#: what spools held before their entries were plain data: never read, dropped with a note
_PICKLED_SUFFIX = ".pkl.z"


class Spool:
    """Results of a map by item index, in ``folder``; ``types``: the dataclasses its results hold."""

    def __init__(self, folder: Path, types: Sequence[type] = ()) -> None:
        self.folder = folder
        self.types = tuple(types)

    def holding(self, *types: type) -> Spool:
        """This spool, its results holding ``types`` too (what the map that fills it knows it returns)."""
        return Spool(self.folder, (*self.types, *(t for t in types if t not in self.types)))

    def _path(self, index: int) -> Path:
        return self.folder / f"{index:06d}{_SUFFIX}"

    def put(self, index: int, result: Any) -> None:
        """Keep ``result`` as item ``index``'s (whole or not at all)."""
        data = plain_bytes(result, self.types)
        with atomic_path(self._path(index)) as tmp:
            tmp.write_bytes(data)

    def load(self, count: int) -> dict[int, Any]:
        """The kept results of items ``0 … count-1``; an entry that cannot be read as plain data is dropped
        (it is computed again)."""
        found: dict[int, Any] = {}
        dropped = 0
        for path in sorted(self.folder.glob(f"*{_PICKLED_SUFFIX}")):
            path.unlink(missing_ok=True)
            dropped += 1
        for path in sorted(self.folder.glob(f"*{_SUFFIX}")):
            stem = path.name.removesuffix(_SUFFIX)
            if not stem.isdigit() or int(stem) >= count:
                continue
            try:
                found[int(stem)] = from_plain_bytes(path.read_bytes(), self.types)
            except Exception:  # truncated by a failing disk, or not plain data: numpy's, zip's and json's errors
                path.unlink(missing_ok=True)
                dropped += 1
        if dropped:
            print(f"note: {self.folder.name}: dropped {dropped} kept result(s) that are not plain data; "
                  "computing them again", file=sys.stderr)  # fmt: skip
        return found

    def __len__(self) -> int:
        return sum(1 for _ in self.folder.glob(f"*{_SUFFIX}"))


@contextlib.contextmanager
def spooled(out: str | os.PathLike[str], key: str, types: Sequence[type] = ()) -> Iterator[Spool]:
    """The :class:`Spool` of the job ``key`` that writes ``out``: kept when the job stops early with at
    least one result in it, removed once the job has written ``out``. ``types``: the dataclasses the
    job's results hold."""
    with work_folder(out, key, keep=lambda folder: len(Spool(folder)) > 0) as folder:
        yield Spool(folder, types)
