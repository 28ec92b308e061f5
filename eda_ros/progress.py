"""The one-line progress bar of batch commands (``eda-ros campaign``, ``eda-ros sweep``) on stderr."""

from __future__ import annotations

import sys
import time
from typing import TextIO

BAR_WIDTH = 30  # [characters]


class ProgressBar:
    """Trials done of ``total``, successes, elapsed time [s] and an ETA [s].

    The ETA is the mean interval between results since the first one (the workers' start-up left out)
    times the trials left, shown once more results than ``workers`` have arrived: parallel workers
    finish their first trials together, and an interval measured across that first round says little.
    """

    def __init__(self, total: int, workers: int = 1, stream: TextIO | None = None) -> None:
        self.total = total
        self.workers = max(1, workers)
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.monotonic()
        self._t_first = self.t0
        self._ran = 0

    def update(self, done: int, ok: int) -> None:
        """One more result arrived: ``done`` trials of ``total`` (earlier runs included), ``ok`` succeeded."""
        now = time.monotonic()
        self._ran += 1
        if self._ran == 1:
            self._t_first = now
        if self._ran > self.workers:
            eta = f"{(now - self._t_first) / (self._ran - 1) * max(self.total - done, 0):.0f} s"
        else:
            eta = "--"
        bar = "#" * int(BAR_WIDTH * done / max(self.total, 1))
        self.stream.write(
            f"\r[{bar:<{BAR_WIDTH}}] {done}/{self.total} trials, {ok} succeeded, "
            f"{now - self.t0:.0f} s, ETA {eta}   "
        )
        self.stream.flush()

    def close(self) -> None:
        """End the line."""
        self.stream.write("\n")
        self.stream.flush()
