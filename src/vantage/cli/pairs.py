"""``key=value`` options (``--acting``, a benchmark's ``--set``): each value read as YAML."""

from __future__ import annotations

import contextlib
from typing import Any

import yaml

from vantage.errors import VantageError


def key_values(pairs: list[str], option: str) -> dict[str, Any]:
    """``key=value`` pairs as a dict, each value read as YAML (``1e-3`` a float, ``false`` a bool,
    ``[64, 128]`` a list); a pair without ``=`` is a one-line error naming ``option``."""
    values: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise VantageError(f"{option} {pair!r}: write it as key=value, e.g. {option} temporal_ensemble=false")
        parsed = yaml.safe_load(value)
        if isinstance(parsed, str):  # YAML 1.1 reads 1e-3 (no dot) as text
            with contextlib.suppress(ValueError):
                parsed = float(parsed)
        values[key] = parsed
    return values
