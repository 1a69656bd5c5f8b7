"""Training: π0, fine-tunes and continuations, all through one loop, into content-addressed checkpoints.

* :mod:`.checkpoints` — the checkpoint folder (layout, written whole, found by key, read, loaded)
* :mod:`.loop` — the one training loop (seeded, weighted batches, mixed precision, resumable)
* :mod:`.resume` — where a run stands, saved as it goes and restored after a stop
* :mod:`.curves` — TensorBoard curves
* :mod:`.pretrain` — π0 on D0 (:func:`train`)
* :mod:`.finetune` — a fine-tune from π0 on D0 ∪ Dθ with the preset's settings, and the forgetting check
* :mod:`.continuation` — a finished π0 trained on for longer, from its saved end state

The names most callers need are importable from here.
"""

from vantage.training.checkpoints import (
    END_STATE,
    LEGACY_WEIGHTS,
    META,
    OPTIMIZER,
    TENSORBOARD,
    WEIGHTS,
    Checkpoint,
    acting_config,
    checkpoint_intact,
    load_policy,
    read_checkpoint,
    run_key,
    state_digest,
    weights_digest,
)
from vantage.training.loop import policy_dataset, sampling_weights, step_precision
from vantage.training.pretrain import train

__all__ = [
    "END_STATE",
    "LEGACY_WEIGHTS",
    "META",
    "OPTIMIZER",
    "TENSORBOARD",
    "WEIGHTS",
    "Checkpoint",
    "acting_config",
    "checkpoint_intact",
    "load_policy",
    "policy_dataset",
    "read_checkpoint",
    "run_key",
    "sampling_weights",
    "state_digest",
    "step_precision",
    "train",
    "weights_digest",
]
