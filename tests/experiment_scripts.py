"""An experiment's script imported by its path under a name of its own: two experiments may both have a
``summarize.py``, and a plain ``import summarize`` would give every test the one imported first."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def load_script(experiment: str, script: str) -> ModuleType:
    """``experiments/<experiment>/<script>.py`` as the module ``<experiment>_<script>`` (loaded once)."""
    name = f"{experiment}_{script}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / experiment / f"{script}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
