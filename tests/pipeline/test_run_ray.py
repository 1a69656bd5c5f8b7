"""The tiny run through the Ray executor gives the local executor's study."""

from __future__ import annotations

from pathlib import Path

import pytest

from run_records import TINY
from run_records import finals as _finals
from run_records import observed as _observed
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.run import run_pipeline

pytestmark = pytest.mark.slow


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_ray_executor_gives_the_same_study(local_run, tmp_path: Path) -> None:
    _, results = local_run
    cfg = config_from_dict({**TINY, "execution": {"executor": "ray", "workers": 2}})
    ray_results = run_pipeline(cfg, tmp_path / "run", progress=False)
    assert _observed(ray_results) == _observed(results)
    assert _finals(ray_results) == _finals(results)
