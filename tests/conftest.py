"""Shared fixtures: a tiny real dataset made once per session (3 scripted Lift demos, raw and rendered
at two views, 48 px), used by the data, policy, training and evaluation tests."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from pathlib import Path

import pytest

from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.viewpoints import Viewpoint


@pytest.fixture(scope="session")
def lift_raw(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("lift") / "demos.hdf5"
    collect_demos("Lift", 3, 0, path, progress=False)
    return path


@pytest.fixture(scope="session")
def lift_default(lift_raw: Path) -> Path:
    return render_dataset(lift_raw, Viewpoint(0, 0), lift_raw.parent / "view_0_0.hdf5", size=48, progress=False).path


@pytest.fixture(scope="session")
def lift_view(lift_raw: Path) -> Path:
    out = lift_raw.parent / "view_30_15.hdf5"
    return render_dataset(lift_raw, Viewpoint(30, 15), out, size=48, progress=False).path


@pytest.fixture(scope="session")
def lift84(lift_raw: Path) -> Path:
    """The demos at 84 px, the size the paper presets' 76 px crops need."""
    return render_dataset(lift_raw, Viewpoint(0, 0), lift_raw.parent / "view_0_0_84.hdf5", size=84, progress=False).path
