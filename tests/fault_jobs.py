"""Jobs that fail on purpose, for the fault tests: module-level in tests/, so local and Ray workers
import them by reference (tests/ is on both their paths)."""

from __future__ import annotations

import os
import time


def dies_on_two(x: int) -> int:
    """Job 2's worker process exits mid-job, as an out-of-memory kill or a segfault would end it."""
    if x == 2:
        time.sleep(0.2)
        os._exit(1)
    return x * 10


def raises_on_two(x: int) -> int:
    if x == 2:
        raise RuntimeError("injected fault")
    return x * 10
