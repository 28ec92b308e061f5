"""YAML as the user writes it: ``1e-6`` and ``5E2`` are numbers, as YAML 1.2 reads them.

PyYAML follows YAML 1.1, whose floats need a dot (``1.0e-6``), so ``1e-6`` arrives as the string
``'1e-6'`` and a numeric parameter refuses it. :func:`safe_load` is ``yaml.safe_load`` with YAML 1.2's
float forms added; everything else reads as before. This module imports nothing of eda_ros.
"""

from __future__ import annotations

import re
from typing import IO, Any

import yaml


class _Loader(yaml.SafeLoader):
    """SafeLoader that also resolves exponent floats without a dot (``1e-6``, ``-2E+3``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def safe_load(stream: str | bytes | IO[Any]) -> Any:
    """``yaml.safe_load`` that reads ``1e-6`` as a float; raises ``yaml.YAMLError`` as it does."""
    return yaml.load(stream, Loader=_Loader)
