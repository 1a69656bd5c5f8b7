"""A tiny real dataset for the policy tests: 2 scripted Lift demos rendered at (0, 0), 32 px."""

from pathlib import Path

import numpy as np
import pytest
import torch

from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.policies.base import ObsSpec, PolicyConfig
from vantage.policies.batches import batch_loader, spec_of_dataset, training_dataset
from vantage.viewpoints import Viewpoint


@pytest.fixture(scope="session")
def lift32(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("policies") / "demos.hdf5"
    collect_demos("Lift", 2, 0, raw, progress=False)
    return render_dataset(raw, Viewpoint(0, 0), raw.parent / "view_0_0.hdf5", size=32, progress=False).path


@pytest.fixture(scope="session")
def spec(lift32: Path) -> ObsSpec:
    return spec_of_dataset(lift32)


@pytest.fixture(autouse=True)
def _torch_threads():
    """One thread (two contend badly on this shared machine) and a fixed seed for every test."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def make_batch(lift32: Path, spec: ObsSpec):
    """``make_batch(config, batch_size=8, seed=0)``: one real batch for the config's frame_stack / seq_length."""

    def make(config: PolicyConfig, batch_size: int = 8, seed: int = 0) -> dict:
        dataset = training_dataset([lift32], spec, frame_stack=config.frame_stack, seq_length=config.seq_length)
        return next(iter(batch_loader(dataset, batch_size, seed)))

    return make


@pytest.fixture
def obs_sequence():
    """``obs_sequence(batch, n)``: n environment observations (no batch or time axis) from a batch."""

    def make(batch: dict, n: int) -> list[dict[str, np.ndarray]]:
        keys = list(batch["obs"])
        size = batch["obs"][keys[0]].shape[0]
        return [{k: batch["obs"][k][i % size, 0].numpy() for k in keys} for i in range(n)]

    return make
