"""Policy families behind one interface (:class:`~vantage.policies.base.Policy`), selected by name.

Families are imported on first use, so choosing ``bc`` never imports diffusers. Other installed
packages add families through the entry-point group ``vantage.policies``: each entry point names a
:class:`~vantage.policies.base.Family` (or a list of them), e.g. in the plugin's ``pyproject.toml``::

    [project.entry-points."vantage.policies"]
    my_policy = "my_lab.vantage_plugin:FAMILY"

A plugin that fails to load is reported in one line naming its package, and the built-in families go
on working; asking for its family by name is then a one-line error.
"""

from __future__ import annotations

import functools
import importlib
import sys
from importlib.metadata import EntryPoint, entry_points

from vantage.entry_points import first_line, package_of
from vantage.errors import VantageError
from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig

#: the entry-point group other packages register policy families in
ENTRY_POINT_GROUP = "vantage.policies"

# family name -> module that defines FAMILIES containing it
_MODULES = {
    "bc": "vantage.policies.robomimic_algos",
    "bc_rnn": "vantage.policies.robomimic_algos",
    "bcq": "vantage.policies.robomimic_algos",
    "bc_transformer": "vantage.policies.robomimic_algos",
    "diffusion": "vantage.policies.diffusion",
    "act": "vantage.policies.act",
}
#: the families that come with Vantage
BUILT_IN_FAMILIES = tuple(_MODULES)


def family_names() -> tuple[str, ...]:
    """Every family that can be asked for by name: the built-in ones, then the plugins'."""
    return (*BUILT_IN_FAMILIES, *plugins())


def get_family(name: str) -> Family:
    """The registered family called ``name``."""
    if name in _MODULES:
        return importlib.import_module(_MODULES[name]).FAMILIES[name]
    families, broken = _load_plugins()
    if name in broken:
        raise VantageError(f"policy family {name!r}: {broken[name]}: fix or uninstall that package")
    if name in families:
        return families[name]
    raise VantageError(f"unknown policy family {name!r}: choose one of {', '.join(family_names())}")


def plugins() -> dict[str, Family]:
    """The families installed packages register (entry-point group ``vantage.policies``), by name.

    A plugin that failed to load is reported here, once per process, in one line on stderr."""
    _report_broken()
    return _load_plugins()[0]


@functools.cache
def _report_broken() -> None:
    for name, why in _load_plugins()[1].items():
        print(f"vantage: warning: policy plugin {name!r} from {why}; the built-in families still work: "
              "fix or uninstall that package", file=sys.stderr)  # fmt: skip


@functools.cache
def _load_plugins() -> tuple[dict[str, Family], dict[str, str]]:
    """Load every entry point once per process: (families by name, why each broken one failed)."""
    families: dict[str, Family] = {}
    broken: dict[str, str] = {}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            found = _families_of(point)
        except Exception as exc:  # a plugin's own bug: keep it out, keep the built-in families
            broken[point.name] = f"{package_of(point)} failed to load ({type(exc).__name__}: {first_line(exc)})"
            continue
        for family in found:
            if family.name in _MODULES or family.name in families:
                print(f"vantage: warning: {package_of(point)} registers policy family {family.name!r}, which "
                      "already exists; it is ignored", file=sys.stderr)  # fmt: skip
                continue
            families[family.name] = family
    return families, broken


def _families_of(point: EntryPoint) -> list[Family]:
    value = point.load()
    found = list(value) if isinstance(value, list | tuple) else [value]
    for family in found:
        if not isinstance(family, Family) or not issubclass(family.policy_class, Policy):
            raise TypeError(f"{point.value} is {type(family).__name__}, not a vantage.policies.base.Family")
    return found


__all__ = [
    "BUILT_IN_FAMILIES",
    "ENTRY_POINT_GROUP",
    "Family",
    "ObsSpec",
    "Policy",
    "PolicyConfig",
    "family_names",
    "get_family",
    "plugins",
]
