"""Helpers shared by tests that drive real nodes from a test-side rclpy node or run them as processes."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from eda_ros.processes import alive as alive  # re-exported for the tests


def spin_until(executor: Any, cond: Callable[[], bool], timeout: float, slice_s: float = 0.01) -> bool:
    """Spin ``executor`` in ``slice_s`` [s] slices until ``cond()`` holds or ``timeout`` [s] passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        executor.spin_once(timeout_sec=slice_s)
    return cond()


