"""What Vantage says of another package's entry point (a policy family, a strategy): where it comes from,
and the first line of why it failed to load."""

from __future__ import annotations

from importlib.metadata import EntryPoint


def package_of(point: EntryPoint) -> str:
    """``package <name>`` of the distribution that declares ``point`` (or its module, without one)."""
    return f"package {point.dist.name}" if point.dist is not None else f"module {point.module}"


def first_line(exc: BaseException) -> str:
    """The first line of an error, at most 160 characters: a plugin's failure in one line."""
    return (str(exc).splitlines() or [""])[0][:160]
