"""Fixtures of the report tests: a fresh synthetic results dict per test."""

from typing import Any

import pytest
from report_data import make_results


@pytest.fixture
def results() -> dict[str, Any]:
    return make_results()
