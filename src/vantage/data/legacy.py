"""Import robomimic datasets recorded with robosuite ≤ 1.4 so their states re-render under 1.5.

robosuite 1.5 replaced the per-arm ``controller_configs`` (``{"type": "OSC_POSE", …}``) with a
composite controller config (``{"type": "BASIC", "body_parts": {"right": {…}}}``). The states and
model XML need no change: :mod:`vantage.data.render` loads each saved model straight into MuJoCo.
The conversion itself is robosuite's own ``refactor_composite_controller_config``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py

from vantage.data.hdf5 import ROBOSUITE_ENV_TYPE, demo_names, env_args, open_dataset, read_mask, validate, write_masks
from vantage.errors import VantageError
from vantage.fileio import atomic_path
from vantage.sim.tasks import TASKS

# robosuite ≤ 1.4 keyword arguments that 1.5 no longer accepts
_DROPPED_KWARGS = ("render_gpu_device_id",)


def is_legacy(meta: dict[str, Any]) -> bool:
    """True when ``env_args`` holds a robosuite ≤ 1.4 per-arm controller config."""
    config = meta.get("env_kwargs", {}).get("controller_configs")
    return isinstance(config, dict) and "body_parts" not in config and "type" in config and config["type"] != "BASIC"


def convert_env_args(meta: dict[str, Any]) -> dict[str, Any]:
    """``env_args`` of a robosuite ≤ 1.4 dataset rewritten for robosuite 1.5."""
    from robosuite.controllers.composite.composite_controller_factory import refactor_composite_controller_config

    meta = json.loads(json.dumps(meta))  # deep copy
    kwargs = meta.setdefault("env_kwargs", {})
    robots = kwargs.get("robots", ["Panda"])
    robot = robots[0] if isinstance(robots, list) else robots
    kwargs["controller_configs"] = refactor_composite_controller_config(kwargs["controller_configs"], robot, ["right"])
    for key in _DROPPED_KWARGS:
        kwargs.pop(key, None)
    meta["env_version_original"] = meta.get("env_version", "≤1.4")
    meta["type"] = meta.get("type", ROBOSUITE_ENV_TYPE)
    return meta


def import_dataset(source: str | os.PathLike[str], out: str | os.PathLike[str]) -> tuple[Path, bool]:
    """Copy a robomimic dataset into Vantage's layout; returns (path, whether metadata was converted)."""
    source, out = Path(source), Path(out)
    with open_dataset(source) as src:
        validate(src, source)
        meta = env_args(src)
        if meta["env_name"] not in TASKS:
            raise VantageError(f"{source}: task {meta['env_name']} is not supported: use one of {', '.join(TASKS)}")
        legacy = is_legacy(meta)
        new_meta = convert_env_args(meta) if legacy else meta
        names = demo_names(src)
        with atomic_path(out) as tmp, h5py.File(tmp, "w") as dst:
            for key in src:
                src.copy(src[key], dst, name=key)
            data = dst["data"]
            data.attrs["env_args"] = json.dumps(new_meta)
            data.attrs["vantage_task"] = meta["env_name"]
            data.attrs["vantage_imported_from"] = source.name
            data.attrs.setdefault("vantage_views", "[]")
            if "total" not in data.attrs:
                data.attrs["total"] = int(sum(data[n]["actions"].shape[0] for n in names))
            if not read_mask(src, "train") and not read_mask(src, "valid"):
                write_masks(dst, {"train": names, "valid": []})
    return out, legacy
