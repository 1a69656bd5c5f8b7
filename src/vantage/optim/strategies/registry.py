"""Strategies by name: the built-in ones register on import, other packages' through an entry point.

A strategy class registers itself with :func:`register_strategy`; configs, the CLI, the study store and
the reports find it by name here. Another installed package adds strategies through the entry-point
group ``vantage.strategies``: each entry point names a :class:`~vantage.optim.strategies.base.Strategy`
subclass (or a list of them), e.g. in the plugin's ``pyproject.toml``::

    [project.entry-points."vantage.strategies"]
    my_search = "my_lab.vantage_plugin:MySearch"

Plugins are loaded once per process, the first time a name is not among the registered ones (or the
whole list is asked for); one that fails to load is reported in one line naming its package, and the
built-in strategies go on working.
"""

from __future__ import annotations

import functools
import sys
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING, TypeVar

from vantage.entry_points import first_line, package_of
from vantage.errors import VantageError

if TYPE_CHECKING:
    from vantage.optim.strategies.base import Strategy

#: the entry-point group other packages register strategies in
ENTRY_POINT_GROUP = "vantage.strategies"

_REGISTRY: dict[str, type[Strategy]] = {}
S = TypeVar("S", bound="type[Strategy]")


def register_strategy(cls: S) -> S:
    """Class decorator: make ``cls`` available by its ``name`` to configs, the CLI and ``vantage run``."""
    if not cls.name or not cls.name.replace("_", "").isalnum():
        raise VantageError(f"strategy class {cls.__name__} needs a name of letters, digits and underscores")
    known = _REGISTRY.get(cls.name)
    if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        raise VantageError(f"strategy name {cls.name!r} is taken by {known.__qualname__}: rename {cls.__qualname__}")
    _REGISTRY[cls.name] = cls
    return cls


def strategy_names() -> tuple[str, ...]:
    """Every registered strategy's name, in registration order (the plugins' after the built-in ones)."""
    _load_plugins()
    return tuple(_REGISTRY)


def strategy_class(name: str) -> type[Strategy]:
    """The registered strategy called ``name`` (a one-line error naming the choices otherwise)."""
    found = known_strategy(name)
    if found is None:
        broken = _load_plugins()
        if name in broken:
            raise VantageError(f"strategy {name!r}: {broken[name]}: fix or uninstall that package")
        raise VantageError(f"unknown strategy {name!r}: choose one of {', '.join(_REGISTRY)}")
    return found


def known_strategy(name: object) -> type[Strategy] | None:
    """The registered class called ``name``, or None (results written by a strategy not installed here)."""
    if str(name) not in _REGISTRY:
        _load_plugins()
    return _REGISTRY.get(str(name))


@functools.cache
def _load_plugins() -> dict[str, str]:
    """Register every entry point's strategies, once per process; returns why each broken one failed."""
    broken: dict[str, str] = {}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            for cls in _strategies_of(point):
                register_strategy(cls)
        except Exception as exc:  # a plugin's own bug: keep it out, keep the built-in strategies
            broken[point.name] = f"{package_of(point)} failed to load ({type(exc).__name__}: {first_line(exc)})"
    for name, why in broken.items():
        print(f"vantage: warning: strategy plugin {name!r} from {why}; the built-in strategies still work: "
              "fix or uninstall that package", file=sys.stderr)  # fmt: skip
    return broken


def _strategies_of(point: EntryPoint) -> list[type[Strategy]]:
    from vantage.optim.strategies.base import Strategy

    value = point.load()
    found = list(value) if isinstance(value, list | tuple) else [value]
    for cls in found:
        if not (isinstance(cls, type) and issubclass(cls, Strategy)):
            raise TypeError(f"{point.value} is not a vantage.optim.strategies.Strategy subclass")
    return found


def table_strategies(table: str) -> tuple[str, ...]:
    """The registered strategies that ``table`` ("table1" or "table2") compares, in column order."""
    chosen = [cls for name in strategy_names() if table in (cls := _REGISTRY[name]).tables]
    return tuple(cls.name for cls in sorted(chosen, key=lambda cls: cls.table_order))
