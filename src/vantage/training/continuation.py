"""Train a finished π0 for longer: go on from its last step instead of training again from step 0.

π0 trains at its config's constant rate, and nothing in a pass depends on how many passes follow, so
the first ``S`` steps of a longer run are the ``S`` steps of the shorter one. A π0 checkpoint keeps
its end state (``end_state.pt``: the random streams, the loader's place in its pass, the losses)
beside its weights and optimizer state, and a longer run started from it is the very run trained
from step 0: the same weights, the same key.

A checkpoint written before checkpoints kept their end state still holds the weights and Adam's
moments. The loader's place is drawn again (the generator replayed through the passes it drew, no
data loaded); the global random streams (dropout, a VAE's noise) cannot be, so they are seeded from
the seed and the step. That run is statistically the longer run, not the same one, and has a key of
its own (``continued_from`` in its metadata says which, and ``exact``).

    vantage train --continue-from runs/pi0 --epochs 30 --dataset D0.hdf5 --out runs/pi0-30

``vantage run`` does the same on its own when a config asks for more epochs than the run folder's
π0 has (:func:`shorter_run`): only an exact continuation is taken there, so the result is the run
the config describes.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import DataLoader

from vantage.errors import VantageError
from vantage.policies.base import Policy, PolicyConfig
from vantage.safe_files import load_state, load_weights
from vantage.training.checkpoints import (
    END_STATE,
    OPTIMIZER,
    WEIGHTS,
    Checkpoint,
    checkpoint_intact,
    datasets_record,
    read_checkpoint,
)
from vantage.training.loop import seed_everything, steps_in_all
from vantage.training.pretrain import Continuation, train
from vantage.training.resume import random_streams, skip_batches


def train_longer(
    shorter: str | os.PathLike[str],
    datasets: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    epochs: int | None = None,
    steps: int | None = None,
    device: str = "cpu",
    threads: int = 1,
    progress: bool = True,
) -> Checkpoint:
    """π0 ``shorter`` trained on to ``epochs`` (or ``steps``) in all, into ``out``; every other setting is
    ``shorter``'s own, and ``datasets`` must be the files it was trained on."""
    base = read_checkpoint(shorter)
    meta = base.meta
    if meta.get("base") is not None:
        raise VantageError(f"{shorter}: a fine-tune: only a π0 can be trained longer")
    if not checkpoint_intact(base.path):
        raise VantageError(f"{shorter}: its files do not match their recorded digests: retrain it")
    if epochs is None and steps is None:
        raise VantageError(f"{shorter}: say how long the longer run is, in epochs or steps")
    if [r["sha256"] for r in datasets_record([Path(p) for p in datasets])] != [r["sha256"] for r in meta["datasets"]]:
        names = ", ".join(r["name"] for r in meta["datasets"])
        raise VantageError(f"{shorter}: trained on other data ({names}): give the same dataset files")
    config = {**meta["config"], "steps": steps}
    if epochs is not None:
        config["epochs"] = epochs
    exact = "end_state_sha256" in meta
    record = {"path": str(base.path), "key": base.key, "steps": meta["steps"], "exact": exact}

    def start(policy: Policy, loader: DataLoader) -> dict[str, Any]:
        return saved_end(base) if exact else rebuilt_end(base, policy, loader)

    continuation = Continuation(start=start, key_part=None if exact else base.key, record=record)
    return train(
        meta["family"],
        meta["preset"],
        datasets,
        out,
        seed=meta["seed"],
        device=device,
        overrides=config,
        threads=threads,
        progress=progress,
        continuation=continuation,
    )


def shorter_run(
    folder: Path, family: str, preset: str, config: PolicyConfig, datasets: Sequence[Path], seed: int
) -> Path | None:
    """The longest finished π0 among ``folder``'s ``pi0-*`` checkpoints that is this run stopped
    earlier: the same family, preset, seed, data and ``config`` but for its length, fewer steps than
    this run trains, and its end state kept, so that going on from it gives this very run. None if
    there is none. A checkpoint's config is read back through ``config``'s class (a setting it predates
    takes its default); ``datasets`` are hashed only once a checkpoint matches in all else."""
    length = {"epochs", "steps"}
    same = config.model_dump(exclude=length)
    record: list[dict[str, str]] | None = None
    found: tuple[int, Path] | None = None
    for path in sorted(folder.glob("pi0-*")):
        try:
            meta = read_checkpoint(path).meta
        except VantageError:
            continue
        if (
            "end_state_sha256" not in meta
            or (meta["family"], meta.get("preset"), meta["seed"]) != (family, preset, seed)
            or type(config).model_validate(meta["config"]).model_dump(exclude=length) != same
        ):
            continue
        total = steps_in_all(config.steps, config.epochs, meta["samples"], config.batch_size)
        if meta["steps"] >= total or (found is not None and meta["steps"] <= found[0]):
            continue
        record = record if record is not None else datasets_record(list(datasets))
        if meta["datasets"] == record and checkpoint_intact(path):
            found = (meta["steps"], path)
    return found[1] if found else None


def saved_end(base: Checkpoint) -> dict[str, Any]:
    """The training state a π0 stood in at its last step, from its three files."""
    state = _load(base.path / END_STATE)
    state["policy"] = _load(base.path / WEIGHTS)
    state["training"] = {**state["training"], "optimizers": _load(base.path / OPTIMIZER)}
    return state


def rebuilt_end(base: Checkpoint, policy: Policy, loader: DataLoader) -> dict[str, Any]:
    """The training state of a π0 that kept no end state: its weights and optimizers, the loader's
    place drawn again, and random streams seeded from the seed and the step (not the run's own)."""
    needs = set(policy.training_state()) - {"optimizers"}
    if needs:
        raise VantageError(
            f"{base.path}: written before checkpoints kept their end state, and a {base.meta['family']} run "
            f"needs its {', '.join(sorted(needs))} too to go on: train it again"
        )
    steps = int(base.meta["steps"])
    pass_start, into_pass = loader_place(loader, steps)
    seed_everything(int(base.meta["seed"]) + steps)
    return {
        "step": steps,
        "losses": [],
        "seconds": float(base.meta["train_seconds"]),
        "policy": _load(base.path / WEIGHTS),
        "training": {"optimizers": _load(base.path / OPTIMIZER)},
        "loader": pass_start,
        "into_pass": into_pass,
        "random": random_streams(),
    }


def loader_place(loader: DataLoader, steps: int) -> tuple[torch.Tensor, int]:
    """(the loader's generator as the pass holding step ``steps`` began, batches of that pass trained),
    as a run of ``steps`` steps from the loader's first pass leaves them (:func:`vantage.training.fit`).
    Each earlier pass is drawn and run out as training runs it out, without loading a batch."""
    done = 0
    while True:
        pass_start = loader.generator.get_state()
        per_pass = len(loader)
        if steps - done <= per_pass:
            return pass_start, steps - done
        batches = iter(loader)
        skip_batches(batches, per_pass)
        next(batches, None)  # the pass runs out: its sampler draws what it draws at its end
        done += per_pass


def _load(path: Path) -> Any:
    """A checkpoint file as plain data: the weights from safetensors, the rest through the restricted unpickler."""
    return load_weights(path) if path.name == WEIGHTS else load_state(path)
