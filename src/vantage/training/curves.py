"""Training curves as TensorBoard scalars (``tensorboard --logdir <checkpoint>/tensorboard``)."""

from __future__ import annotations

import time
from pathlib import Path

#: steps between two samples/s points of the training curves
THROUGHPUT_EVERY = 20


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
