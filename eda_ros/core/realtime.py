"""Process set-up for control loops: single-threaded BLAS and a frozen garbage collector."""

from __future__ import annotations

import gc

from threadpoolctl import threadpool_limits

_limits: threadpool_limits | None = None


def single_threaded_blas() -> None:
    """Limit OpenBLAS/MKL to one thread in this process.

    Tiny matrices gain nothing from BLAS threads, and on a loaded 2-core machine their spin-waits
    turned a 30 us law evaluation into 1.7 ms (measured).
    """
    global _limits
    if _limits is None:
        # threadpoolctl limits the libraries loaded so far: load SciPy's own OpenBLAS (used by the law's
        # LAPACK calls) first, so the limit holds whatever the caller imported before
        import scipy.linalg  # noqa: F401

        _limits = threadpool_limits(limits=1, user_api="blas")


def prepare_control_process() -> None:
    """Call once after set-up, before a 1 kHz loop starts: single-threaded BLAS, then ``gc.freeze()``."""
    single_threaded_blas()
    gc.collect()
    gc.freeze()
