"""PyBullet, imported without the build-time banner its module init prints on stdout.

The banner would corrupt machine-readable output such as ``eda-ros trial --json``.
"""

from __future__ import annotations

import os
import sys
from types import ModuleType


def _quiet_import() -> ModuleType:
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        import pybullet
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb = _quiet_import()
