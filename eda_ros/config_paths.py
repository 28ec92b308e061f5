"""Where the YAML configuration files of eda_ros live, in the source tree and when installed.

One lookup for every component: :func:`config_dir` is the source tree's ``config/`` when it exists next to
the imported ``eda_ros`` package (running from a checkout, pytest), otherwise the installed share directory
``<prefix>/share/eda_ros/config`` found through the ament index (imported lazily, so ROS-free code that never
needs it does not pay for it).
"""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "eda_ros"
_SOURCE_CONFIG = Path(__file__).resolve().parent.parent / "config"


def config_dir() -> Path:
    """Directory of the configuration files: ``<source tree>/config`` if present, else the package share dir.

    Raises ``FileNotFoundError`` when neither exists (not a checkout and eda_ros not installed).
    """
    if _SOURCE_CONFIG.is_dir():
        return _SOURCE_CONFIG
    prefix_config = Path(sys.prefix) / "share" / PACKAGE / "config"
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE)) / "config"
    except (ImportError, LookupError, OSError):  # not importable, not indexed, AMENT_PREFIX_PATH unset
        pass
    if prefix_config.is_dir():
        return prefix_config  # installed into this interpreter's prefix (our venv), AMENT_PREFIX_PATH unset
    raise FileNotFoundError(
        f"config: no source tree config/ at {_SOURCE_CONFIG}, no {prefix_config}, and package {PACKAGE!r} "
        "is not in the ament index (is AMENT_PREFIX_PATH set? source .venv/bin/activate)"
    )


def config_file(name: str) -> Path:
    """Path of the configuration file ``name`` (e.g. ``"sim_bridge.yaml"``) in :func:`config_dir`.

    Absolute ``name`` is returned unchanged; a missing file raises ``FileNotFoundError`` naming the path.
    """
    p = Path(name)
    if p.is_absolute():
        return p
    path = config_dir() / p
    if not path.is_file():
        raise FileNotFoundError(f"config: {path} does not exist")
    return path
