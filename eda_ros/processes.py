"""Child processes that end with their parent (Linux), so a killed driver leaves none behind; whether a
process runs and which processes are below it (Linux /proc)."""

from __future__ import annotations

import ctypes
import sys
from pathlib import Path

PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h): the signal the process gets when its parent exits


def die_with_parent(sig: int) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent exits (no-op off Linux). Call it in
    the child; a parent that died before the call is not noticed (check ``os.getppid()`` after it)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, sig)


def alive(pid: int) -> bool:
    """Process ``pid`` is running (a zombie waiting for its reaper counts as gone)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except (OSError, IndexError):
        return False


def _children() -> dict[int, list[int]]:
    """Parent pid -> child pids of every process."""
    out: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
        out.setdefault(ppid, []).append(int(d.name))
    return out


def descendants(pid: int) -> list[int]:
    """``pid`` and every process below it now (children, their children, ...), whatever their process
    group or session."""
    tree = _children()
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += tree.get(p, [])
    return out
