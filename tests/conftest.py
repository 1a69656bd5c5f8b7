"""Shared fixtures: a tiny real dataset made once per session (3 scripted Lift demos, raw and rendered
at two views, 48 px), used by the data, policy, training and evaluation tests; one tiny uninterrupted
`vantage run` shared by the pipeline and fault tests; a local Ray instance per module. The simulator
fixtures are made once for the whole session however many pytest-xdist workers ask for them
(:func:`made_once`): they are read-only to the tests, which copy what they change.

Tests marked ``long`` (minutes each: the policies' memorization checks) run only with ``--long``
(``make test-all``); the default suite leaves them out."""

import os
import shutil
from collections.abc import Callable

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from filelock import FileLock

from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.viewpoints import Viewpoint

if TYPE_CHECKING:
    from vantage.pipeline.run_results import RunResults

TESTS_DIR = Path(__file__).resolve().parent


def pytest_configure(config: pytest.Config) -> None:
    """Load triton (where torch ships it) before any test makes a GL context: the tests that draw with
    MuJoCo's own renderer would otherwise crash a later torch import in the same worker."""
    from vantage.sim.render import load_triton_before_gl

    load_triton_before_gl()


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


def made_once(tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[Path], object]) -> Path:
    """The folder ``shared-<name>`` that ``make(folder)`` filled, made once per test session: xdist's
    workers share the parent of their temporary folders, and the first to ask makes it under a file lock
    while the others wait (a folder left half-made by a crash is made again)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / f"shared-{name}"
    with FileLock(str(folder) + ".lock"):
        if not (folder / ".made").exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True)
            make(folder)
            (folder / ".made").touch()
    return folder


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> tuple[Path, "RunResults"]:
    """An uninterrupted `vantage run` of ``run_records.TINY`` (its folder and results), made once; a test
    that changes a run works on a copy of the folder."""
    from run_records import TINY
    from vantage.pipeline.config import config_from_dict
    from vantage.pipeline.run import run_pipeline
    from vantage.pipeline.run_results import load_results

    folder = made_once(tmp_path_factory, "tiny_run", lambda f: run_pipeline(config_from_dict(TINY), f / "run",
                                                                         progress=False))  # fmt: skip
    return folder / "run", load_results(folder / "run")


def _demos(folder: Path) -> None:
    collect_demos("Lift", 3, 0, folder / "demos.hdf5", progress=False)


@pytest.fixture(scope="session")
def lift_raw(tmp_path_factory) -> Path:
    return made_once(tmp_path_factory, "lift", _demos) / "demos.hdf5"


def _rendered(tmp_path_factory, lift_raw: Path, view: Viewpoint, name: str, size: int) -> Path:
    """``lift_raw`` rendered from ``view`` at ``size`` px, once per session, beside it."""

    def render(folder: Path) -> None:
        render_dataset(lift_raw, view, folder / name, size=size, progress=False)

    return made_once(tmp_path_factory, name.removesuffix(".hdf5"), render) / name


@pytest.fixture(scope="session")
def lift_default(tmp_path_factory, lift_raw: Path) -> Path:
    return _rendered(tmp_path_factory, lift_raw, Viewpoint(0, 0), "view_0_0.hdf5", 48)


@pytest.fixture(scope="session")
def lift_view(tmp_path_factory, lift_raw: Path) -> Path:
    return _rendered(tmp_path_factory, lift_raw, Viewpoint(30, 15), "view_30_15.hdf5", 48)


@pytest.fixture(scope="session")
def lift84(tmp_path_factory, lift_raw: Path) -> Path:
    """The demos at 84 px, the size the paper presets' 76 px crops need."""
    return _rendered(tmp_path_factory, lift_raw, Viewpoint(0, 0), "view_0_0_84.hdf5", 84)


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
