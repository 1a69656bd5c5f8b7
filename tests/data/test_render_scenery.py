"""Rendering training data in randomized scenery: each demo in a look of its own, the same looks every
time, keyed and recorded apart from the fixed arena's file."""

import json

import h5py
import numpy as np

from vantage.data.hdf5 import IMAGE_KEY, demo_names, info
from vantage.data.render import render_dataset, render_key
from vantage.fileio import file_digest
from vantage.sim.scenery import Scenery
from vantage.viewpoints import Viewpoint

LOOKS = Scenery("randomized", seed=2)


def _frames(path) -> dict[str, np.ndarray]:
    with h5py.File(path) as f:
        return {n: f["data"][n]["obs"][IMAGE_KEY][()] for n in demo_names(f)}


def test_each_demo_gets_a_look_of_its_own_the_same_every_time(lift_raw, lift_view, tmp_path):
    view = Viewpoint(30, 15)
    first = render_dataset(lift_raw, view, tmp_path / "a.hdf5", size=48, scenery=LOOKS, progress=False)
    again = render_dataset(lift_raw, view, tmp_path / "b.hdf5", size=48, scenery=LOOKS, progress=False)
    looks, same, fixed = _frames(first.path), _frames(again.path), _frames(lift_view)
    assert all(np.array_equal(looks[n], same[n]) for n in looks)  # deterministic
    assert all(not np.array_equal(looks[n][0], fixed[n][0]) for n in looks)  # not the fixed arena
    names = sorted(looks)
    assert not np.array_equal(looks[names[0]][0], looks[names[1]][0])  # a look per demo
    assert render_dataset(lift_raw, view, first.path, size=48, scenery=LOOKS, progress=False).reused
    with h5py.File(first.path) as f:
        key = f["data"].attrs["vantage_render_key"]
        assert json.loads(f["data"].attrs["vantage_scenery"]) == {"kind": "randomized", "seed": 2}
    digest = file_digest(lift_raw)
    assert key == render_key(digest, view, 48, "faces50", scenery=LOOKS) != render_key(digest, view, 48, "faces50")
    assert info(first.path).scenery == LOOKS.as_dict() and info(lift_view).scenery is None
    with h5py.File(lift_view) as f:
        assert "vantage_scenery" not in f["data"].attrs  # a fixed arena's file keeps its bytes and key
