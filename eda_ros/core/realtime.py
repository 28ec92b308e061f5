"""Process set-up for control loops (single-threaded BLAS, a frozen garbage collector, a short GIL switch
interval, SCHED_FIFO for the loop thread) and their timing."""

from __future__ import annotations

import gc
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

_limits: threadpool_limits | None = None

RT_PRIORITY_MAX = 99  # highest SCHED_FIFO priority on Linux
# [s] a thread waiting for the GIL makes the holder drop it after this long (CPython's default is 5 ms):
# the 1 kHz loop thread then waits at most this for an executor thread that runs Python
GIL_SWITCH_INTERVAL = 0.0005
# [s] default longest sleep of a loop thread (the nodes' ``wake_slice``): see :func:`sleep_until`
WAKE_SLICE = 1e-4
# the process's other threads (executor, middleware) run this far below the loop's SCHED_FIFO priority
SUPPORT_PRIORITY_OFFSET = 10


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
    """Call once after set-up, before a 1 kHz loop starts: single-threaded BLAS, the GIL switch interval
    ``GIL_SWITCH_INTERVAL``, then ``gc.freeze()``."""
    single_threaded_blas()
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    gc.collect()
    gc.freeze()


def set_realtime_priority(priority: int) -> str:
    """Put the calling thread under SCHED_FIFO at ``priority`` (1..99; 0 leaves the normal scheduler).

    Returns "" on success (or for 0), else why not, e.g. no permission: that needs root, CAP_SYS_NICE or
    an ``rtprio`` limit in /etc/security/limits.conf (as lbr_fri_ros2_stack's ``rt_prio`` does). The
    caller's loop then runs on under the normal scheduler. ValueError for a priority outside 0..99.
    """
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= RT_PRIORITY_MAX:
        raise ValueError(f"rt_priority: expected an integer in [0, {RT_PRIORITY_MAX}], got {priority!r}")
    if priority == 0:
        return ""
    if not hasattr(os, "sched_setscheduler"):
        return "SCHED_FIFO is not available on this platform"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        return (f"SCHED_FIFO priority {priority} refused ({exc.strerror}): needs root, CAP_SYS_NICE or an "
                "rtprio limit; running under the normal scheduler")
    return ""


def raise_other_threads(priority: int) -> tuple[int, str]:
    """Put every other thread of this process that runs under the normal scheduler (the executor thread,
    the middleware's receive and event threads) under SCHED_FIFO at ``priority`` (1..99; 0 changes nothing).

    Why: a SCHED_FIFO loop waits for the messages those threads deliver and for the GIL they hold; under
    the normal scheduler other processes preempt them, and the loop is as late as they are (priority
    inversion). Measured with ``python -m sim_bridge.node`` and ``python -m
    eda_ros.nodes.impedance_controller`` started by hand (realtime), 60 s of commanding, on 2 cores shared
    with other users' test runs (load average 5-10), counting ``watchdog`` lines in the controller's log
    and reading both loops' exit lines: with only the loop threads under SCHED_FIFO, 21 and 94 trips,
    controller p99 period 4.0-4.2 ms; with the other threads at 70, no trip, p99 1.06 ms, max 6.4 ms, 98 %
    of the simulator's commanded steps with a fresh command (53 % before).
    Returns (threads raised, "" or why not).
    """
    if priority == 0:
        return 0, ""
    me = threading.get_native_id()
    raised = 0
    for entry in sorted(os.listdir("/proc/self/task")):
        tid = int(entry)
        try:
            if tid == me or os.sched_getscheduler(tid) != os.SCHED_OTHER:
                continue
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except OSError as exc:
            return raised, f"SCHED_FIFO priority {priority} for the other threads refused ({exc.strerror})"
        raised += 1
    return raised, ""


def sleep_until(deadline: float, wake_slice: float, spin: float = 0.0) -> None:
    """Return at ``deadline`` [s, ``time.monotonic``]: sleep in pieces of at most ``wake_slice`` [s]
    (0 = one sleep), then busy-wait the last ``spin`` [s].

    Why pieces: a virtual CPU that idles for longer than its host's halt-polling window (about 200 us on
    the KVM machines measured) is descheduled by the host, and the next control step runs on cold caches:
    a 1 kHz step that costs 70 us after 150 us sleeps cost 220-250 us after sleeps of 200 us or more
    (deserialize a JointState + ``EdaController.step``). Waking at least every ``wake_slice`` keeps the
    vCPU; other threads still run in between. On bare metal it only costs the extra wake-ups.
    """
    while True:
        remaining = deadline - spin - time.monotonic()
        if remaining <= 0.0:
            break
        time.sleep(min(remaining, wake_slice) if wake_slice > 0.0 else remaining)
    while time.monotonic() < deadline:
        pass


class LoopLogger(Protocol):
    """What :func:`enter_realtime_loop` logs to (an rclpy node's logger)."""

    def info(self, message: str) -> object: ...

    def warning(self, message: str) -> object: ...


def enter_realtime_loop(priority: int, logger: LoopLogger) -> None:
    """:func:`set_realtime_priority` for the calling loop thread, then :func:`raise_other_threads` at
    ``SUPPORT_PRIORITY_OFFSET`` below it; logs what it got (info), or why not (one warning)."""
    refused = set_realtime_priority(priority)
    if refused:
        logger.warning(f"rt_priority: {refused}")
        return
    if priority:
        logger.info(f"loop thread: SCHED_FIFO priority {priority}")
        support = max(1, priority - SUPPORT_PRIORITY_OFFSET)
        raised, why = raise_other_threads(support)
        if why:
            logger.warning(f"rt_priority: {why}")
        else:
            logger.info(f"other threads (executor, middleware): SCHED_FIFO priority {support} "
                        f"({raised} threads)")


class PeriodStats:
    """Periods between consecutive :meth:`mark` calls of a loop, over the last ``capacity`` marks.

    ``mark`` costs one clock read and one array store (no allocation), so a 1 kHz loop can call it
    every cycle; :meth:`summary` computes the percentiles when asked.
    """

    def __init__(
        self, nominal_period: float, capacity: int = 120_000, clock: Callable[[], int] = time.monotonic_ns
    ) -> None:
        """``nominal_period`` [s]; ``clock`` returns integer nanoseconds."""
        if not nominal_period > 0.0:
            raise ValueError(f"nominal_period: must be > 0 s, got {nominal_period!r}")
        if capacity < 2:
            raise ValueError(f"capacity: must be >= 2, got {capacity!r}")
        self.nominal_period = nominal_period
        self._clock = clock
        self._t = np.zeros(capacity, dtype=np.int64)
        self._n = 0

    def reset(self) -> None:
        """Forget every mark (e.g. after the loop paused: that gap is no period of the loop)."""
        self._n = 0

    def mark(self) -> None:
        """Record now (monotonic clock)."""
        self._t[self._n % self._t.size] = self._clock()
        self._n += 1

    @property
    def count(self) -> int:
        """Marks since the last reset."""
        return self._n

    def periods(self) -> NDArray[np.float64]:
        """The recorded periods [s], oldest first (at most ``capacity - 1``)."""
        n, cap = self._n, self._t.size
        t = self._t[:n] if n <= cap else np.roll(self._t, -(n % cap))
        return np.diff(t) * 1e-9

    def summary(self, late_factor: float = 1.2) -> str:
        """'N cycles, last M periods over T s: p50 / p99 / max X / Y / Z ms, P % > late_factor x nominal'."""
        p = self.periods()
        if p.size == 0:
            return f"{self._n} cycles, no period measured"
        late = float(np.mean(p > late_factor * self.nominal_period))
        p50, p99 = np.percentile(p, [50.0, 99.0]) * 1e3
        return (
            f"{self._n} cycles, last {p.size} periods over {p.sum():.3f} s: p50 / p99 / max {p50:.3f} / "
            f"{p99:.3f} / {p.max() * 1e3:.3f} ms, {late * 100:.2f} % > {late_factor:g} x "
            f"{self.nominal_period * 1e3:g} ms"
        )
