"""Pretrain π0; checkpoints addressed by what produced them (fine-tunes: :mod:`vantage.finetuning`).

A checkpoint is a folder::

    policy.json        family, preset, config, obs spec, seed, datasets (name + SHA-256), base, key, loss
    model.safetensors  the family's state_dict (safetensors, :mod:`vantage.safe_files`)
    optimizer.pt       π0 only: its optimizers' state (Adam's moments), for a fine-tune that carries them on
    end_state.pt       π0 only: the rest of where training stood at its last step (random streams, the
                       loader's place, the losses), so a longer run can go on from it (:mod:`vantage.continuation`)
    tensorboard/       training curves (loss and its terms, learning rate, samples/s): ``tensorboard --logdir``

Nothing in it is unpickled: the weights are safetensors, the optimizer and end states tensors in plain
containers read with ``torch.load(weights_only=True)``. A folder in the layout before that (``weights.pt``,
a pickle) is refused in one line naming the one-time conversion, ``vantage checkpoint convert --trust``.

Its ``key`` hashes (family, config, dataset digests, seed, base key), so asking for a run that
exists already returns it instead of training again. The folder is written under a temporary
name and renamed at the end; until then ``.<out name>.partial/`` beside it holds the curves and the
state of the run at its last save (at most a minute old), from which the same run, started again, goes on.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import random
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from pydantic import ValidationError
from torch.utils.data import ConcatDataset, DataLoader
from tqdm import tqdm

from vantage import protocols
from vantage.errors import VantageError, validation_message
from vantage.execution import torch_threads
from vantage.fileio import (
    atomic_path,
    disk_refusals_named,
    file_digest,
    json_digest,
    make_parent,
    work_folder,
    write_json,
)
from vantage.policies import get_family
from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig, Precision, key_values
from vantage.policies.batches import batch_loader, spec_of_dataset, training_dataset
from vantage.safe_files import MODEL, load_state, load_weights, save_state, save_weights

META = "policy.json"
WEIGHTS = MODEL  # model.safetensors
#: the weights of the layout before safetensors: a pickle, never loaded but by `vantage checkpoint convert --trust`
LEGACY_WEIGHTS = "weights.pt"
OPTIMIZER = "optimizer.pt"
END_STATE = "end_state.pt"
TENSORBOARD = "tensorboard"
RESUME_STATE = "resume.pt"
#: steps between two samples/s points of the training curves
THROUGHPUT_EVERY = 20
#: seconds of training between two saved resume states (each after a step, wherever it falls in a pass)
RESUME_EVERY_S = 60.0


#: ``start(policy, loader)``: the state a run goes on from, as :func:`training_state` makes it
StartState = Callable[[Policy, DataLoader], dict[str, Any]]


@dataclass(frozen=True)
class Continuation:
    """Where a π0 run starts instead of step 0: ``start`` builds the state; ``key_part`` is None when
    the result is the very run trained from step 0 (its key unchanged), else what sets it apart;
    ``record`` goes into the checkpoint's metadata."""

    start: StartState
    key_part: str | None
    record: dict[str, Any]


@dataclass(frozen=True)
class Checkpoint:
    path: Path
    meta: dict[str, Any]
    reused: bool = False

    @property
    def key(self) -> str:
        return self.meta["key"]


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def resolve_device(device: str) -> str:
    if device not in ("cpu", "cuda", "auto"):
        raise VantageError(f"unknown device {device!r}: use cpu, cuda or auto")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise VantageError("--device cuda but no CUDA device is visible: use --device cpu")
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
            raise VantageError(f"--acting {key}: not a setting of how a trained {family.name} policy acts ({choices})")
    try:
        return family, family.policy_class.config_class(**{**meta["config"], **acting})
    except ValidationError as exc:
        raise VantageError(f"--acting: {validation_message(exc)}") from None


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


def policy_dataset(policy: Policy, datasets: Sequence[Path], split: str = "train"):
    """The union of ``datasets``' ``split`` demos, windowed as ``policy`` trains on them."""
    cfg = policy.config
    return training_dataset(
        datasets,
        policy.spec,
        frame_stack=cfg.frame_stack,
        seq_length=cfg.seq_length,
        split=split,
        dataset_keys=getattr(policy, "dataset_keys", ("actions",)),
        future_images=policy.future_images,
    )


def steps_in_all(steps: int | None, epochs: int, samples: int, batch_size: int) -> int:
    """Gradient steps of a run: ``steps`` when given, else ``epochs`` passes of ``samples`` in batches."""
    return steps if steps is not None else epochs * max(1, math.ceil(samples / batch_size))


def fit(
    policy: Policy,
    datasets: Sequence[Path],
    steps: int | None,
    epochs: int,
    seed: int,
    progress: bool,
    label: str,
    *,
    learning_rate: Callable[[int, int], float] | None = None,
    base_fraction: float | None = None,
    precision: Precision | None = None,
    resume: ResumePoint,
    start: StartState | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Train ``policy`` on the union of ``datasets`` for ``steps`` (or ``epochs``) gradient steps;
    returns what the run did (steps, losses, time) and its state after the last step.

    ``learning_rate(step, total)``, when given, is written into every optimizer before each step
    (a fine-tune's schedule; π0 trains at its config's rate). ``base_fraction`` draws that share
    of every batch from the first dataset (D0) instead of sampling the union uniformly. Each step runs in
    ``precision`` (default: the policy config's; :func:`step_precision`). The training
    curves go into ``resume``'s folder (:class:`CurveWriter`), the state is saved there at most every
    ``RESUME_EVERY_S`` seconds, and a run stopped earlier goes on from its last saved step. A run with
    nothing saved of its own starts from ``start(policy, loader)`` when given (a shorter run's end,
    :mod:`vantage.continuation`) instead of step 0.
    """
    cfg = policy.config
    data = policy_dataset(policy, datasets)
    total = steps_in_all(steps, epochs, len(data), cfg.batch_size)
    weights = None
    if base_fraction is not None and isinstance(data, ConcatDataset):
        weights = sampling_weights([len(part) for part in data.datasets], base_fraction)
    loader = batch_loader(data, cfg.batch_size, seed, cfg.num_workers, weights=weights)
    optimizers = policy.optimizers()
    step, losses, earlier_seconds, into_pass = 0, [], 0.0, 0
    saved, origin = resume.load(), "saved by a run that stopped"
    if saved is None and start is not None:
        saved, origin = start(policy, loader), "the end of the shorter run it goes on from"
        if saved["step"] >= total:
            raise VantageError(
                f"the run to go on from trained {saved['step']} steps already and this one trains {total}: "
                "ask for more epochs or steps"
            )
    if saved is not None:
        step, losses, earlier_seconds, into_pass = restore_training(policy, loader, saved)
        if progress:
            print(f"{label}: going on from step {step} of {total}, {origin}", file=sys.stderr)
    started = time.perf_counter()
    bar = tqdm(total=total, initial=step, desc=label, unit="step", disable=not progress)
    curves = CurveWriter(resume.curves, cfg.batch_size, first_step=step)
    pass_start = loader.generator.get_state()
    while step < total:
        pass_start = loader.generator.get_state()  # with into_pass, enough to draw this pass again
        batches = iter(loader)
        if into_pass:  # a run saved part-way through this pass: draw its order again, skip what it trained on
            skip_batches(batches, into_pass)
            set_random_streams(saved_streams(saved))
        for batch in batches:
            if learning_rate is not None:
                set_learning_rate(optimizers, learning_rate(step, total))
            with step_precision(policy.device, precision or cfg.precision):
                losses.append(policy.train_step(batch))
            bar.update(1)
            if len(losses) % 10 == 0:
                bar.set_postfix(loss=f"{np.mean(losses[-10:]):.4f}")
            curves.add(step, losses[-1], policy.loss_terms, optimizers[0].param_groups[0]["lr"])
            step, into_pass = step + 1, into_pass + 1
            if step == total:
                break
            if resume.due():
                curves.flush()
                seconds = earlier_seconds + time.perf_counter() - started
                resume.save(training_state(policy, pass_start, into_pass, step, losses, seconds))
        if step < total:  # the pass ran out; at the last step, where it stopped is the end state's
            into_pass = 0
    bar.close()
    curves.close()
    seconds = earlier_seconds + time.perf_counter() - started
    fitted = {
        "steps": total,
        "samples": len(data),
        "first_loss": losses[0],
        "final_loss": float(np.mean(losses[-10:])),
        "train_seconds": round(seconds, 2),
        "samples_per_s": round(total * cfg.batch_size / seconds, 2),
    }
    if saved is not None:
        fitted["resumed_at_step"] = int(saved["step"])
    return fitted, training_state(policy, pass_start, into_pass, step, losses, seconds)


def step_precision(device: torch.device, precision: Precision) -> torch.autocast:
    """The context a training step runs in: bf16 is torch's automatic mixed precision (matrix products
    and convolutions in bfloat16, reductions, losses, weights and optimizer state in float32); fp32 is
    a no-op. Entered per step: autocast caches its bfloat16 copies of the weights until it exits, and
    they go stale at the optimizer's step. No loss scaling is needed, as bfloat16 has float32's range."""
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16")


def training_state(
    policy: Policy, pass_start: torch.Tensor, into_pass: int, step: int, losses: list[float], seconds: float
) -> dict[str, Any]:
    """Everything a run needs to go on from ``step`` exactly as if it had not stopped: weights,
    optimizers (and the family's schedules), every random stream, and where it stands in its pass
    over the data (the loader's generator as the pass began, and the batches trained on since)."""
    return {
        "step": step,
        "losses": losses,
        "seconds": seconds,
        "policy": policy.state_dict(),
        "training": policy.training_state(),
        "loader": pass_start,
        "into_pass": into_pass,
        "random": random_streams(),
    }


def random_streams() -> dict[str, Any]:
    """The global random streams a training step may draw from (torch's, NumPy's, Python's)."""
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def saved_streams(saved: dict[str, Any]) -> dict[str, Any]:
    """The random streams of a saved state (one saved before states could stand inside a pass kept
    them at its top level)."""
    return saved["random"] if "random" in saved else {k: saved[k] for k in ("torch", "numpy", "python")}


def set_random_streams(streams: dict[str, Any]) -> None:
    torch.set_rng_state(streams["torch"])
    np.random.set_state(streams["numpy"])
    random.setstate(streams["python"])


def skip_batches(batches: Iterator[Any], count: int) -> None:
    """Advance a loader's iterator past ``count`` batches, decoding as few as it can.

    In this process (``num_workers == 0``) only the sampler's indices are drawn, through the iterator's
    ``_next_index`` (torch has no public way to skip); with worker processes, whose indices are handed
    out ahead, the batches are loaded and dropped.
    """
    next_index = getattr(batches, "_next_index", None)
    in_process = getattr(batches, "_num_workers", 1) == 0 and callable(next_index)
    for _ in range(count):
        next_index() if in_process else next(batches)


def restore_training(policy: Policy, loader: DataLoader, saved: dict[str, Any]) -> tuple[int, list[float], float, int]:
    """Put back what :func:`training_state` saved; returns (step, losses, seconds trained so far,
    batches of the current pass already trained on). The caller puts the random streams back once more
    after :func:`skip_batches`, for a state saved inside a pass, so that skipping cannot move them."""
    policy.load_state_dict(saved["policy"])
    policy.load_training_state(saved["training"])  # after the weights: a family may reset its EMA there
    loader.generator.set_state(saved["loader"])
    set_random_streams(saved_streams(saved))
    return int(saved["step"]), list(saved["losses"]), float(saved["seconds"]), int(saved.get("into_pass", 0))


def set_learning_rate(optimizers: Sequence[torch.optim.Optimizer], rate: float) -> None:
    for optimizer in optimizers:
        for group in optimizer.param_groups:
            group["lr"] = rate


class CurveWriter:
    """TensorBoard scalars of a training run: ``loss/total`` and the family's ``loss/<term>`` every
    step, ``learning_rate``, and ``samples_per_s`` every ``THROUGHPUT_EVERY`` steps. A resumed run
    (``first_step`` > 0) purges the points it is about to write again."""

    def __init__(self, folder: Path, batch_size: int, first_step: int = 0) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(str(folder), purge_step=first_step or None)
        self.batch_size = batch_size
        self._window = time.perf_counter()

    def add(self, step: int, loss: float, terms: dict[str, float], learning_rate: float) -> None:
        self.writer.add_scalar("loss/total", loss, step)
        for name, value in terms.items():
            self.writer.add_scalar(f"loss/{name}", value, step)
        self.writer.add_scalar("learning_rate", learning_rate, step)
        if (step + 1) % THROUGHPUT_EVERY == 0:
            now = time.perf_counter()
            self.writer.add_scalar("samples_per_s", THROUGHPUT_EVERY * self.batch_size / (now - self._window), step)
            self._window = now

    def flush(self) -> None:
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


class ResumePoint:
    """The folder beside a checkpoint's ``out`` where its training run keeps what it has done so far:
    the training curves and the state to go on from.

    A state may be saved after any step: it holds the loader's generator as the current pass began and
    how many of that pass's batches were trained on, so a run that goes on draws the pass's order again,
    skips those batches and ends with the same weights as one that never stopped. The state is written
    at most every ``every_s`` seconds of training, under a temporary name and renamed.
    """

    def __init__(self, folder: Path, key: str, every_s: float) -> None:
        self.folder, self.key, self.every_s = folder, key, every_s
        self._last = time.perf_counter()

    @property
    def curves(self) -> Path:
        return self.folder / TENSORBOARD

    @property
    def state_path(self) -> Path:
        return self.folder / RESUME_STATE

    def due(self) -> bool:
        return time.perf_counter() - self._last >= self.every_s

    def load(self) -> dict[str, Any] | None:
        """The saved state of this very run, or None (nothing saved, or a file cut short); with None,
        the curves a stopped attempt left are cleared, since the run starts again from step 0."""
        saved = None
        if self.state_path.is_file():
            with contextlib.suppress(Exception):  # truncated, foreign or not plain data: many errors, all "start over"
                saved = load_state(self.state_path)
        if isinstance(saved, dict) and saved.get("key") == self.key:
            return saved
        shutil.rmtree(self.curves, ignore_errors=True)
        return None

    def save(self, state: dict[str, Any]) -> None:
        with atomic_path(self.state_path) as tmp:
            save_state({**state, "key": self.key}, tmp)
        self._last = time.perf_counter()


@contextlib.contextmanager
def resumable(out: Path, key: str) -> Iterator[ResumePoint]:
    """The :class:`ResumePoint` of the run ``key`` that writes ``out``, in its :func:`work_folder`.

    It is kept when training stops early (an error, a kill) after saving a pass, so that the same run
    started again goes on from there. After the checkpoint is written (:func:`write_checkpoint` moves
    the curves into it) it is removed.
    """
    with work_folder(out, key, keep=lambda folder: (folder / RESUME_STATE).is_file()) as folder:
        yield ResumePoint(folder, key, RESUME_EVERY_S)


def sampling_weights(sizes: Sequence[int], base_fraction: float) -> torch.Tensor:
    """Per-sample weights over concatenated parts: the first part gets ``base_fraction`` of the mass,
    the others share the rest by size."""
    rest = sum(sizes[1:])
    first = torch.full((sizes[0],), base_fraction / sizes[0], dtype=torch.float64)
    others = torch.full((rest,), (1.0 - base_fraction) / rest, dtype=torch.float64)
    return torch.cat([first, others])


def datasets_record(datasets: Sequence[Path]) -> list[dict[str, str]]:
    return [{"name": p.name, "sha256": file_digest(p)} for p in datasets]


def train(
    family_name: str,
    preset: str,
    datasets: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    device: str = "cpu",
    overrides: dict[str, Any] | None = None,
    threads: int = 1,
    progress: bool = True,
    continuation: Continuation | None = None,
) -> Checkpoint:
    """Train π0 of ``family_name`` with ``preset`` on ``datasets`` (or find it trained already); with
    ``continuation``, go on from a shorter run's end instead of step 0 (:mod:`vantage.continuation`)."""
    family = get_family(family_name)
    config = family.config(preset, overrides)
    paths = [Path(p) for p in datasets]
    if not paths:
        raise VantageError("no dataset given: give π0's training data, D0")
    spec = spec_of_dataset(paths[0])
    record = datasets_record(paths)
    payload = {
        "family": family.name,
        "config": key_values(config),
        "datasets": record,
        "seed": seed,
        "base": None,
        "spec": spec.as_dict(),  # what the policy reads: a checkpoint made on other inputs is not this one
    }
    if continuation is not None and continuation.key_part:  # not this run from step 0: another key
        payload["continued_from"] = continuation.key_part
    key = run_key(payload)
    if found := existing_checkpoint(Path(out), key):
        return found
    with torch_threads(threads):  # the user's --threads for this run, restored after it
        seed_everything(seed)
        policy = family.policy_class(config, spec, resolve_device(device))
        with resumable(Path(out), key) as resume:
            label = f"train {family.name}"
            start = continuation.start if continuation is not None else None
            fitted, end = fit(
                policy, paths, config.steps, config.epochs, seed, progress, label, resume=resume, start=start
            )
            meta = {
                "family": family.name,
                "preset": preset,
                "config": config.model_dump(mode="json"),
                "spec": spec.as_dict(),
                "seed": seed,
                "datasets": record,
                "base": None,
                "key": key,
                **fitted,
            }
            if continuation is not None:
                meta["continued_from"] = continuation.record
            checkpoint = write_checkpoint(
                Path(out), policy, meta, with_optimizer=True, curves=resume.curves, end_state=end
            )
        return checkpoint
