"""Child processes that end with their parent (Linux), so a killed driver leaves none behind."""

from __future__ import annotations

import ctypes
import sys

PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h): the signal the process gets when its parent exits


def die_with_parent(sig: int) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent exits (no-op off Linux). Call it in
    the child; a parent that died before the call is not noticed (check ``os.getppid()`` after it)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, sig)
