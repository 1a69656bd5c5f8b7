"""Vantage: choose the camera viewpoints to fine-tune a visuomotor policy on.

Viewpoint selection as Bayesian optimization over the hemisphere of camera
placements (Vantage paper, Sec. III). Subpackages: :mod:`vantage.viewpoints`
(the space Θ), :mod:`vantage.sim` (robosuite tasks, camera, fast renderer).
"""

from vantage.errors import VantageError

__version__ = "0.1.0"

__all__ = ["VantageError", "__version__"]
