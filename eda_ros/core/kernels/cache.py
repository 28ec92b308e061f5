"""Numba's cache of the kernels, dropped whenever any module of the package changed.

Numba keys a cached kernel on its own source file only, yet the machine code of a kernel includes the
kernels it calls from the other modules (``step`` calls ``law``, which calls ``linalg`` ...): after an edit
of ``linalg.py`` alone, ``law.py``'s cached code would still run the old formula. A digest of every module
is stored beside the cache; when it differs, the package's cache files are removed and the kernels
compile again on first use (about 20 s once).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

STAMP = "eda_ros_kernels.sha256"


def source_digest(package_dir: Path) -> str:
    """SHA-256 over the names and contents of the package's modules."""
    h = hashlib.sha256()
    for path in sorted(package_dir.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def drop_if_stale(package_dir: Path, cache_dir: Path) -> bool:
    """Remove the cache files of the package's modules from ``cache_dir`` unless its stamp matches the
    sources; then write the stamp. Returns whether anything was dropped. A cache dir that cannot be
    written is left alone (Numba then compiles in memory)."""
    digest = source_digest(package_dir)
    stamp = cache_dir / STAMP
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    modules = {path.stem for path in package_dir.glob("*.py")}
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        for path in cache_dir.iterdir():
            if path.suffix in (".nbi", ".nbc") and path.name.split(".")[0] in modules:
                path.unlink(missing_ok=True)
        stamp.write_text(digest)
    except OSError:
        return False
    return True
