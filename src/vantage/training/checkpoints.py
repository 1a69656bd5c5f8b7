"""The checkpoint folder: its layout, how it is written (under a temporary name, renamed at the end),
found again by key, checked whole, read and loaded as a policy.

A checkpoint is a folder::

    policy.json        family, preset, config, obs spec, seed, datasets (name + SHA-256), base, key, loss
    model.safetensors  the family's state_dict (safetensors, :mod:`vantage.safe_files`)
    optimizer.pt       π0 only: its optimizers' state (Adam's moments), for a fine-tune that carries them on
    end_state.pt       π0 only: the rest of where training stood at its last step (random streams, the
                       loader's place, the losses), so a longer run can go on from it (:mod:`.continuation`)
    tensorboard/       training curves (loss and its terms, learning rate, samples/s): ``tensorboard --logdir``

Nothing in it is unpickled: the weights are safetensors, the optimizer and end states tensors in plain
containers read with ``torch.load(weights_only=True)``. A folder in the layout before that (``weights.pt``,
a pickle) is refused in one line naming the one-time conversion, ``vantage checkpoint convert --trust``.

Its ``key`` hashes (family, config, dataset digests, seed, base key), so asking for a run that
exists already returns it instead of training again.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from pydantic import ValidationError

from vantage import protocols
from vantage.errors import SettingError, VantageError, validation_message
from vantage.fileio import (
    disk_refusals_named,
    file_digest,
    json_digest,
    make_parent,
    write_json,
)
from vantage.policies import get_family
from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig
from vantage.safe_files import MODEL, load_weights, save_state, save_weights

META = "policy.json"


WEIGHTS = MODEL  # model.safetensors


#: the weights of the layout before safetensors: a pickle, never loaded but by `vantage checkpoint convert --trust`
LEGACY_WEIGHTS = "weights.pt"


OPTIMIZER = "optimizer.pt"


END_STATE = "end_state.pt"


TENSORBOARD = "tensorboard"


@dataclass(frozen=True)
class Checkpoint:
    path: Path
    meta: dict[str, Any]
    reused: bool = False

    @property
    def key(self) -> str:
        return self.meta["key"]


def resolve_device(device: str) -> str:
    if device not in ("cpu", "cuda", "auto"):
        raise SettingError("device", device, "use cpu, cuda or auto")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise SettingError("device", device, "no CUDA device is visible: use cpu")
    return device


def read_checkpoint(path: str | os.PathLike[str]) -> Checkpoint:
    path = Path(path)
    meta_path = path / META
    if meta_path.is_file() and not (path / WEIGHTS).is_file() and (path / LEGACY_WEIGHTS).is_file():
        raise VantageError(
            f"{path}: a checkpoint in the old layout ({LEGACY_WEIGHTS}, a pickle that could run code when loaded): "
            f"if you trust where it came from, convert it once with `vantage checkpoint convert {path} --trust`"
        )
    if not meta_path.is_file() or not (path / WEIGHTS).is_file():
        raise VantageError(f"{path}: not a Vantage policy checkpoint (no {META} and {WEIGHTS}): train one first")
    try:
        meta = json.loads(meta_path.read_text())
        if not {"family", "key", "config", "spec"} <= set(meta):
            raise KeyError("fields")
    except (ValueError, KeyError):
        raise VantageError(f"{meta_path}: damaged checkpoint metadata: retrain") from None
    return Checkpoint(path, meta)


def load_policy(
    path: str | os.PathLike[str], device: str = "cpu", acting: dict[str, Any] | None = None
) -> tuple[Policy, Checkpoint]:
    """A checkpoint's policy with its weights, ready to act; ``acting`` changes settings of how it acts
    (the family's ``acting_settings``, e.g. ACT's temporal ensembling), never its weights."""
    checkpoint = read_checkpoint(path)
    meta = checkpoint.meta
    family, config = acting_config(meta, acting)
    policy = family.policy_class(config, ObsSpec.from_dict(meta["spec"]), resolve_device(device))
    state = load_weights(checkpoint.path / WEIGHTS, policy.device)
    try:
        policy.load_state_dict(state)
    except (RuntimeError, KeyError) as exc:
        message = str(exc).splitlines()[0][:120]
        raise VantageError(f"{path}: weights do not fit a {meta['family']} policy ({message}): retrain") from None
    return policy, checkpoint


def acting_config(meta: dict[str, Any], acting: dict[str, Any] | None = None) -> tuple[Family, PolicyConfig]:
    """A checkpoint's family and config (its ``policy.json`` ``meta``), with ``acting``'s settings of how it
    acts; a key the family does not list in ``acting_settings``, or a bad value, is a one-line error."""
    family = get_family(meta["family"])
    acting = dict(acting or {})
    allowed = family.policy_class.acting_settings
    for key in acting:
        if key not in allowed:
            choices = ", ".join(sorted(allowed)) or "none: it acts as it was trained"
            raise SettingError("acting", key, f"not a setting of how a trained {family.name} policy acts ({choices})")
    try:
        return family, family.policy_class.config_class(**{**meta["config"], **acting})
    except ValidationError as exc:
        raise VantageError(f"acting settings: {validation_message(exc)}") from None


def run_key(payload: dict[str, Any]) -> str:
    """The key of a training or fine-tuning run: its inputs, and the policy protocol past version 1."""
    if protocols.key_parts("policy"):
        payload = {**payload, "protocol": protocols.version("policy")}
    return json_digest(payload, 24)


def write_checkpoint(
    out: Path,
    policy: Policy,
    meta: dict[str, Any],
    *,
    with_optimizer: bool = False,
    curves: Path | None = None,
    end_state: dict[str, Any] | None = None,
) -> Checkpoint:
    """Write weights (and optionally the optimizers' state, the training ``curves`` folder and the
    run's ``end_state`` less what the weights and optimizer files hold) and metadata (with the files'
    digests) under a temporary name, then rename."""
    meta = {**meta, "weights_sha256": weights_digest(policy)}
    make_parent(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        with disk_refusals_named(out):
            save_weights(policy.state_dict(), tmp / WEIGHTS)
            meta["weights_file_sha256"] = file_digest(tmp / WEIGHTS)
            if with_optimizer:
                save_state([o.state_dict() for o in policy.optimizers()], tmp / OPTIMIZER)
                meta["optimizer_sha256"] = file_digest(tmp / OPTIMIZER)
            if end_state is not None:
                save_state(without_files(end_state), tmp / END_STATE)
                meta["end_state_sha256"] = file_digest(tmp / END_STATE)
            if curves is not None and curves.exists():
                shutil.move(curves, tmp / TENSORBOARD)
            write_json(tmp / META, meta)
            if out.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
                os.replace(out, old / out.name)
                os.replace(tmp, out)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return Checkpoint(out, meta)


def existing_checkpoint(out: Path, key: str) -> Checkpoint | None:
    """The checkpoint at ``out`` if it is this very run; an error if ``out`` holds another run."""
    if not out.exists():
        return None
    checkpoint = None
    with contextlib.suppress(VantageError):
        checkpoint = read_checkpoint(out)
    if checkpoint is None:
        if any(out.iterdir()):
            raise VantageError(f"{out}: exists and is not a checkpoint: choose another --out")
        return None
    if checkpoint.key != key:
        raise VantageError(
            f"{out}: holds another run ({checkpoint.meta['family']}, key {checkpoint.key}): "
            "choose another --out or remove it"
        )
    if not checkpoint_intact(out):
        print(f"note: {out.name}: its weights do not match the digest recorded when they were written "
              "(truncated or edited): training again", file=sys.stderr)  # fmt: skip
        return None
    return Checkpoint(checkpoint.path, checkpoint.meta, reused=True)


def checkpoint_intact(path: str | os.PathLike[str]) -> bool:
    """Whether the checkpoint folder ``path`` is whole: its metadata reads and its weights (and the
    optimizer state, where recorded) match the digests written beside them at training time."""
    path = Path(path)
    try:
        meta = json.loads((path / META).read_text())
        if not isinstance(meta, dict):
            return False
        if "weights_file_sha256" in meta:
            if file_digest(path / WEIGHTS) != meta["weights_file_sha256"]:
                return False
        elif state_digest(load_weights(path / WEIGHTS)) != meta.get("weights_sha256"):
            return False  # written before file digests: the digest of the tensors it loads to
    except Exception:  # missing, truncated or foreign: json's and safetensors' errors are many
        return False
    for name, field in ((OPTIMIZER, "optimizer_sha256"), (END_STATE, "end_state_sha256")):
        digest = meta.get(field)
        if digest is not None and not ((path / name).is_file() and file_digest(path / name) == digest):
            return False
    return True


def without_files(state: dict[str, Any]) -> dict[str, Any]:
    """A :func:`training_state` less what a checkpoint's weights and optimizer files hold already."""
    rest = {k: v for k, v in state.items() if k != "policy"}
    rest["training"] = {k: v for k, v in state["training"].items() if k != "optimizers"}
    return rest


def weights_digest(policy: Policy) -> str:
    """SHA-256 over a policy's tensors, to show which weights a run started from."""
    return state_digest(policy.state_dict())


def state_digest(state: Any) -> str:
    """SHA-256 (24 hex digits) over a state dict's keys and tensors (the same for both layouts of its file)."""
    digest = hashlib.sha256()

    def visit(value: Any) -> None:
        if isinstance(value, dict):
            for k in sorted(value, key=str):
                digest.update(str(k).encode())
                visit(value[k])
        elif isinstance(value, torch.Tensor):
            digest.update(value.detach().cpu().contiguous().numpy().tobytes())
        elif isinstance(value, np.ndarray):
            digest.update(np.ascontiguousarray(value).tobytes())
        elif isinstance(value, list | tuple):
            for item in value:
                visit(item)
        else:
            digest.update(repr(value).encode())

    visit(state)
    return digest.hexdigest()[:24]


def datasets_record(datasets: Sequence[Path]) -> list[dict[str, str]]:
    return [{"name": p.name, "sha256": file_digest(p)} for p in datasets]
