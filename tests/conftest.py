"""Shared fixtures: simulator environments are slow to build (~3 s), so tests share them per module."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
