"""Merge datasets into one training file: D0 ∪ Dθ, or D0 ∪ several views for viewpoint randomization.

Demos are renamed demo_0 … demo_{N-1} in input order and remember where they came from
(``vantage_source``, ``vantage_source_demo``, ``vantage_view``). Each part's ``mask/train`` and
``mask/valid`` carry over under the new names, so every demo of every part is listed exactly once
(a part without masks goes to train). The public reference code lists the base demos twice in
``mask/train`` and never the new ones; that is the defect this fixes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import h5py

from vantage.data.hdf5 import (
    IMAGE_KEY,
    demo_names,
    env_args,
    open_dataset,
    read_mask,
    render_profile_of,
    validate,
    write_masks,
)
from vantage.errors import VantageError
from vantage.fileio import atomic_path


def _signature(f: h5py.File) -> tuple[str, tuple, tuple, str]:
    """What must agree between parts: task, observation keys with shapes, action shape, render profile."""
    first = f["data"][demo_names(f)[0]]
    obs = tuple(sorted((k, first["obs"][k].shape[1:]) for k in first.get("obs", {})))
    return env_args(f)["env_name"], obs, first["actions"].shape[1:], render_profile_of(f)


def merge_datasets(parts: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str]) -> Path:
    """Write the union of ``parts`` to ``out`` (atomically)."""
    if len(parts) < 2:
        raise VantageError("merge needs at least two datasets: give D0 and one or more rendered views")
    paths = [Path(p) for p in parts]
    if Path(out).resolve() in {p.resolve() for p in paths}:
        raise VantageError(f"{out}: the output is also an input: write the merge to a new file")
    views: list[list[float]] = []
    total = 0
    with atomic_path(out) as tmp, h5py.File(tmp, "w") as dst:
        data = dst.create_group("data")
        splits: dict[str, list[str]] = {"train": [], "valid": []}
        reference = None
        for path in paths:
            with open_dataset(path) as src:
                validate(src, path, states=False)
                signature = _signature(src)
                if reference is None:
                    reference = (path, signature)
                    data.attrs["env_args"] = src["data"].attrs["env_args"]
                    data.attrs["vantage_render_profile"] = signature[3]
                    if "vantage_low_dim_keys" in src["data"].attrs:  # an import's own state keys
                        data.attrs["vantage_low_dim_keys"] = src["data"].attrs["vantage_low_dim_keys"]
                elif signature != reference[1]:
                    raise VantageError(f"{path}: {_mismatch(signature, reference[1])} (first part: {reference[0]})")
                valid = set(read_mask(src, "valid"))
                part_views = json.loads(src["data"].attrs.get("vantage_views", "[]"))
                views += [v for v in part_views if v not in views]
                for old in demo_names(src):
                    new = f"demo_{len(data)}"
                    src.copy(src["data"][old], data, name=new)
                    group = data[new]
                    group.attrs["vantage_source"] = path.name
                    group.attrs["vantage_source_demo"] = old
                    total += int(group["actions"].shape[0])
                    splits["valid" if old in valid else "train"].append(new)
        data.attrs["total"] = total
        data.attrs["vantage_views"] = json.dumps(views)
        data.attrs["vantage_merged_from"] = json.dumps([p.name for p in paths])
        write_masks(dst, splits)
    return Path(out)


def _mismatch(got: tuple, want: tuple) -> str:
    if got[0] != want[0]:
        return f"a dataset of task {got[0]}, not {want[0]}: merge datasets of one task"
    if got[2] != want[2]:
        return f"actions of shape {got[2]}, not {want[2]}: merge datasets made with one controller"
    if any(k == IMAGE_KEY for k, _ in got[1]) != any(k == IMAGE_KEY for k, _ in want[1]):
        return "rendered and unrendered parts mixed: render every part with `vantage render` first"
    if got[3] != want[3]:
        return f"images of render profile {got[3]!r}, not {want[3]!r}: render every part with one --profile"
    return f"other observation keys or shapes {dict(got[1])}: render every part at the same --size"
