"""The pipeline tests' view of the shared tiny run."""

from __future__ import annotations

from pathlib import Path

import pytest

from vantage.pipeline.run_results import RunResults


@pytest.fixture
def local_run(tiny_run) -> tuple[Path, RunResults]:
    """The shared tiny run (tests that change a run work on a copy of its folder)."""
    return tiny_run
