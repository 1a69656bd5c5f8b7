"""Vantage: choose the camera viewpoints to fine-tune a visuomotor policy on.

Viewpoint selection as Bayesian optimization over the hemisphere of camera
placements (Vantage paper, Sec. III). Subpackages: :mod:`vantage.viewpoints`
(the space Θ), :mod:`vantage.sim` (robosuite tasks, camera, fast renderer).
"""

import os

# Headless rendering unless the user chose otherwise; must be set before MuJoCo is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from vantage.errors import VantageError

__version__ = "0.1.0"

__all__ = ["VantageError", "__version__"]
