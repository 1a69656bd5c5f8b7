"""Simulation: robosuite tasks with a camera placed at any viewpoint, and a fast offscreen renderer.

Headless EGL rendering is selected when :mod:`vantage` is imported, unless ``MUJOCO_GL`` is set
(software llvmpipe on a machine without a GPU; the NVIDIA driver where there is one). robosuite's
import-time warnings (private macro file, optional robot packages) are kept off the console.
"""

import logging

logging.getLogger("robosuite_logs").addFilter(lambda record: record.levelno >= logging.ERROR)
