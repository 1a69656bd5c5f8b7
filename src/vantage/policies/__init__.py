"""Policy families behind one interface (:class:`~vantage.policies.base.Policy`), selected by name.

Families are imported on first use, so choosing ``bc`` never imports diffusers.
"""

from __future__ import annotations

import importlib

from vantage.errors import VantageError
from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig

# family name -> module that defines FAMILIES containing it
_MODULES = {
    "bc": "vantage.policies.robomimic_algos",
    "bc_rnn": "vantage.policies.robomimic_algos",
    "bcq": "vantage.policies.robomimic_algos",
    "bc_transformer": "vantage.policies.robomimic_algos",
    "diffusion": "vantage.policies.diffusion",
    "act": "vantage.policies.act",
}
FAMILY_NAMES = tuple(_MODULES)


def get_family(name: str) -> Family:
    """The registered family called ``name``."""
    if name not in _MODULES:
        raise VantageError(f"unknown policy family {name!r}: choose one of {', '.join(FAMILY_NAMES)}")
    module = importlib.import_module(_MODULES[name])
    return module.FAMILIES[name]


__all__ = ["FAMILY_NAMES", "Family", "ObsSpec", "Policy", "PolicyConfig", "get_family"]
