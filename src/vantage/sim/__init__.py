"""Simulation: robosuite tasks with a camera placed at any viewpoint, and a fast offscreen renderer.

Importing this package selects headless EGL rendering unless ``MUJOCO_GL`` is already set
(software llvmpipe on a machine without a GPU; the NVIDIA driver where there is one).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
