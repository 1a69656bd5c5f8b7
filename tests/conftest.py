"""Shared fixtures: a tiny real dataset made once per session (3 scripted Lift demos, raw and rendered
at two views, 48 px), used by the data, policy, training and evaluation tests; one tiny uninterrupted
`vantage run` shared by the pipeline and fault tests; a local Ray instance per module.

Tests marked ``long`` (minutes each: the policies' memorization checks) run only with ``--long``
(``make test-all``); the default suite leaves them out."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.viewpoints import Viewpoint

if TYPE_CHECKING:
    from vantage.pipeline.run_results import RunResults

TESTS_DIR = Path(__file__).resolve().parent


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--long", action="store_true", help="also run the tests marked long (minutes each)")


#: the session fixtures that run the simulator (scripted demos, renders, a whole tiny run)
SIM_FIXTURES = frozenset({"lift_raw", "lift_default", "lift_view", "lift84", "tiny_run"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:  # the fast lane (`-m "not sim"`) is what runs without the simulator
        if SIM_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.sim)
    if config.getoption("--long"):
        return
    long = [item for item in items if item.get_closest_marker("long")]
    if long:
        config.hook.pytest_deselected(items=long)
        items[:] = [item for item in items if not item.get_closest_marker("long")]


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> tuple[Path, "RunResults"]:
    """An uninterrupted `vantage run` of ``run_records.TINY`` (its folder and results), made once."""
    from run_records import TINY
    from vantage.pipeline.config import config_from_dict
    from vantage.pipeline.run import run_pipeline

    out = tmp_path_factory.mktemp("tiny_run") / "run"
    return out, run_pipeline(config_from_dict(TINY), out, progress=False)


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


@pytest.fixture(scope="module")
def ray_instance():
    """A local Ray instance started by the caller (one per test module), as a notebook or script would;
    its workers get tests/ on their path, so they import the tests' module-level job functions."""
    import ray

    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        object_store_memory=100 * 2**20,
        runtime_env={"env_vars": {"PYTHONPATH": str(TESTS_DIR)}},
    )
    yield ray
    ray.shutdown()
