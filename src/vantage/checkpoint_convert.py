"""The one-time conversion of a checkpoint from the pickled layout (``weights.pt``) to plain data.

Checkpoints written before :mod:`vantage.safe_files` kept their weights as a ``torch.save`` pickle and
their end state with numpy arrays, which only an unrestricted unpickler reads: loading such a file
runs whatever its writer put in it. The program refuses that layout; this conversion reads it once,
only when told to trust it (``vantage checkpoint convert PATH --trust``), and even then through
PyTorch's restricted unpickler with numpy's array reconstruction allowed and nothing else (a file that
needs any other global is refused, not converted), and writes the same tensors as
``model.safetensors`` and the optimizer and end states as plain containers. The weights' digest
over their tensors (``weights_sha256``, what fine-tunes, continuations and landscapes check) is the
same before and after; the file digests in ``policy.json`` are those of the new files. The folder is
converted in a copy beside it and swapped in whole.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from vantage.errors import VantageError
from vantage.fileio import file_digest, write_json
from vantage.safe_files import load_weights, save_state, save_weights
from vantage.training import END_STATE, LEGACY_WEIGHTS, META, OPTIMIZER, WEIGHTS, state_digest


def convert_checkpoint(path: str | os.PathLike[str], *, trust: bool) -> Path:
    """Convert the checkpoint folder ``path`` in place; ``trust`` must be given (its pickles are loaded)."""
    import json

    path = Path(path)
    if not (path / META).is_file():
        raise VantageError(f"{path}: not a checkpoint folder (no {META})")
    if (path / WEIGHTS).is_file():
        raise VantageError(f"{path}: already in the plain-data layout ({WEIGHTS}): nothing to convert")
    if not (path / LEGACY_WEIGHTS).is_file():
        raise VantageError(f"{path}: has neither {WEIGHTS} nor {LEGACY_WEIGHTS}: not a checkpoint")
    if not trust:
        raise VantageError(
            f"{path}: converting reads its old pickled files: pass --trust only for a checkpoint whose origin you trust"
        )
    meta = json.loads((path / META).read_text())
    state = _read_legacy(path / LEGACY_WEIGHTS)
    if meta.get("weights_sha256") not in (None, state_digest(state)):
        raise VantageError(f"{path}: {LEGACY_WEIGHTS} does not match its recorded digest (edited?): not converted")
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.convert.", dir=path.parent))
    try:
        work = tmp / path.name
        shutil.copytree(path, work)
        save_weights(state, work / WEIGHTS)
        if state_digest(load_weights(work / WEIGHTS)) != state_digest(state):
            raise VantageError(f"{path}: the converted weights do not load to the same tensors: not converted")
        (work / LEGACY_WEIGHTS).unlink()
        meta["weights_sha256"] = state_digest(state)
        meta["weights_file_sha256"] = file_digest(work / WEIGHTS)
        for name, field in ((OPTIMIZER, "optimizer_sha256"), (END_STATE, "end_state_sha256")):
            if (work / name).is_file():
                save_state(_read_legacy(work / name), work / name)
                meta[field] = file_digest(work / name)
        write_json(work / META, meta)
        aside = tmp / "old"
        os.replace(path, aside)
        os.replace(work, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


def _read_legacy(path: Path):
    """A file of the old layout: tensors, containers and numpy arrays, through the restricted unpickler."""
    import pickle
    import warnings

    import numpy as np
    import torch
    from numpy.core.multiarray import _reconstruct

    dtypes = [type(np.dtype(t)) for t in (np.bool_, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16,
                                          np.uint32, np.uint64, np.float16, np.float32, np.float64)]  # fmt: skip
    try:
        with warnings.catch_warnings(), torch.serialization.safe_globals([_reconstruct, np.ndarray, np.dtype, *dtypes]):
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        first = str(exc).split(".")[0].splitlines()[0][:80]
        raise VantageError(
            f"{path}: holds objects beyond tensors and numpy arrays ({first}): not converted, since loading it could "
            "run code"
        ) from None
